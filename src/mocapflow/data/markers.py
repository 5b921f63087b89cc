"""Markers: labelled 3-D points over time, NaN where a marker is missing."""

from __future__ import annotations

import numpy as np

from mocapflow.data.axes import check_up_axis, reorientation
from mocapflow.data.checks import float_array, rate_hz, unique_names
from mocapflow.data.channel import VectorChannel
from mocapflow.data.frames import Frames
from mocapflow.data.registry import register_type
from mocapflow.errors import ParameterError, UnknownNameError

__all__ = ["Markers"]


@register_type("mocapflow.Markers", "Labelled 3-D marker trajectories (N, M, 3), NaN where missing")
class Markers(Frames):
    """Marker trajectories.

    Parameters
    ----------
    labels : list of str, length M
        Marker labels as in the file (duplicates allowed; ``Subject:`` prefixes kept).
    positions : array_like, shape (N, M, 3)
        Positions in ``unit``; NaN where a marker is missing.
    rate : float
        Hz.
    start : float, default 0
        Time of the first frame (s).
    unit : str, optional
    residuals : array_like, shape (N, M), optional
        Reconstruction residuals (``unit``); negative or NaN where invalid.
    descriptions : list of str, optional
    up_axis : {"x", "y", "z"}, optional
        The lab frame's vertical axis (:mod:`mocapflow.data.axes`); ``None`` when unknown.
    filled : array_like of bool, shape (N, M), optional
        True where a sample was filled rather than measured (:meth:`fill_gaps`).
    fills : list of mocapflow.analysis.gapfill.Fill, optional
        What filled them, gap by gap (:meth:`fills_table`).
    """

    def __init__(self, labels, positions, rate: float, start: float = 0.0, unit: str = "",
                 residuals=None, descriptions=None, up_axis: str | None = None, filled=None,
                 fills=None) -> None:
        positions = float_array(positions, name="positions")
        labels = [str(x) for x in labels]
        if positions.ndim != 3 or positions.shape[2] != 3 or positions.shape[1] != len(labels):
            raise ParameterError(f"positions must have shape (N, {len(labels)}, 3); got {positions.shape}")
        rate = rate_hz(rate)
        self.labels = labels
        self.positions = positions
        self.rate = rate
        self.start = float(start)
        self.unit = str(unit)
        self.residuals = None if residuals is None else np.asarray(residuals, dtype=np.float64)
        if self.residuals is not None and self.residuals.shape != positions.shape[:2]:
            raise ParameterError(f"residuals must have shape {positions.shape[:2]}; got {self.residuals.shape}")
        self.descriptions = list(descriptions) if descriptions is not None else [""] * len(labels)
        self.up_axis = None if up_axis is None else check_up_axis(up_axis)
        self.filled = None if filled is None else np.asarray(filled, dtype=bool)
        if self.filled is not None and self.filled.shape != positions.shape[:2]:
            raise ParameterError(f"filled must have shape {positions.shape[:2]}; got {self.filled.shape}")
        self.fills = list(fills or [])

    @property
    def n_frames(self) -> int:
        """The number of frames ``N``."""
        return int(self.positions.shape[0])

    @property
    def n_markers(self) -> int:
        """The number of markers ``M``."""
        return len(self.labels)

    @property
    def nan_fraction(self) -> float:
        """Share of (frame, marker) samples that are missing."""
        if self.positions.size == 0:
            return 0.0
        return float(np.isnan(self.positions).any(axis=2).mean())

    def index(self, label: str | int) -> int:
        """The column of marker ``label`` (or a checked integer index); an unknown label raises
        :class:`~mocapflow.errors.UnknownNameError` naming the close labels.

        Parameters
        ----------
        label : str or int
            A marker's label, or its column.

        Returns
        -------
        int

        Raises
        ------
        UnknownNameError
            If there is no such label.
        ParameterError
            If an integer index is out of range.
        """
        if isinstance(label, (int, np.integer)):
            if not 0 <= int(label) < self.n_markers:
                raise ParameterError(f"marker index {label} out of range 0..{self.n_markers - 1}")
            return int(label)
        try:
            return self.labels.index(label)
        except ValueError:
            raise UnknownNameError("marker", label, self.labels) from None

    def __getitem__(self, label: str | int) -> VectorChannel:
        """One marker's trajectory as a :class:`VectorChannel` (a view)."""
        i = self.index(label)
        return VectorChannel(self.positions[:, i], rate=self.rate, start=self.start,
                             name=self.labels[i], unit=self.unit)

    def _with(self, positions, rate=None, start=None, up_axis=None) -> "Markers":
        """New positions, residuals dropped; the fill flags kept when the frames are the same."""
        same_frames = rate is None and start is None
        return Markers(self.labels, positions, self.rate if rate is None else rate,
                       self.start if start is None else start, self.unit, descriptions=self.descriptions,
                       up_axis=up_axis or self.up_axis, filled=self.filled if same_frames else None,
                       fills=self.fills if same_frames else None)

    def reoriented(self, up: str = "z") -> "Markers":
        """The markers in a lab frame whose vertical axis is ``up`` (a 90-degree rotation,
        :func:`mocapflow.data.axes.reorientation`; a copy when already so). Residuals are dropped.

        Parameters
        ----------
        up : {"x", "y", "z"}
            The vertical axis of the new frame.

        Returns
        -------
        Markers
        """
        up = check_up_axis(up)
        if self.up_axis is None:
            raise ParameterError("the markers' up axis is unknown; set markers.up_axis first "
                                 "(mocapflow.data.axes.detect_up_axis can tell it from the data)")
        rotated = self.positions @ reorientation(self.up_axis, up).T
        return self._with(rotated, up_axis=up)

    def fill_gaps(self, method: str = "auto", max_gap: float | None = None, *, only=None, donor=None,
                  cluster=None, edges: bool = True) -> "Markers":
        """The markers with their gaps filled and flagged (:func:`mocapflow.analysis.gapfill.fill_gaps`).

        ``method`` is one of ``"auto"``, ``"linear"``, ``"spline"``, ``"pattern"``, ``"rigid"``,
        ``"pca"`` (see that module), or ``"cubic"``/``"nearest"``: each marker interpolated
        alone over all its valid samples (:meth:`Channel.fill_gaps`). Gaps longer than ``max_gap``
        seconds stay NaN; leading and trailing gaps are filled only by ``"pattern"``, ``"rigid"``,
        ``"pca"`` and ``"auto"`` (from their one side), unless ``edges`` is False.

        Parameters
        ----------
        method : str
            See above.
        max_gap : float, optional
            Longest gap filled, in seconds; ``None`` fills every gap.
        only : sequence of str or int, optional, keyword-only
            Fill only these markers (default all).
        donor : str or int, optional, keyword-only
            The donor marker of ``"pattern"``.
        cluster : sequence of str or int, optional, keyword-only
            The rigid cluster of ``"rigid"``.
        edges : bool, keyword-only
            Whether leading and trailing gaps are filled by the methods that can.

        Returns
        -------
        Markers
        """
        from mocapflow.analysis.gapfill import METHODS, fill_gaps

        if method in METHODS:
            return fill_gaps(self, method=method, max_gap=max_gap, only=only, donor=donor, cluster=cluster,
                             edges=edges)
        out = np.stack([self[i].fill_gaps(method, max_gap).values for i in range(self.n_markers)], axis=1) \
            if self.n_markers else self.positions.copy()
        mask = np.isnan(self.positions).any(axis=2) & ~np.isnan(out).any(axis=2)
        return self.with_filled(out, mask, [])

    def with_filled(self, positions, mask, fills) -> "Markers":
        """These markers with ``positions`` where ``mask`` (N, M) says they were filled: the flags added
        to :attr:`filled`, ``fills`` to :attr:`fills`, residuals 0 at the filled samples.

        Parameters
        ----------
        positions : array_like, shape (N, M, 3)
            The positions with the filled samples.
        mask : array_like of bool, shape (N, M)
            True where a sample was filled.
        fills : sequence of Fill
            The records of the fills.

        Returns
        -------
        Markers
        """
        mask = np.asarray(mask, dtype=bool)
        filled = mask if self.filled is None else (self.filled | mask)
        residuals = None
        if self.residuals is not None or mask.any():
            residuals = np.where(np.isnan(self.positions).any(axis=2), -1.0, 0.0) \
                if self.residuals is None else self.residuals.copy()
            residuals[mask] = 0.0
        return Markers(self.labels, positions, self.rate, self.start, self.unit, residuals=residuals,
                       descriptions=self.descriptions, up_axis=self.up_axis, filled=filled,
                       fills=self.fills + list(fills))

    def fills_table(self):
        """The gaps met by :meth:`fill_gaps` as a :class:`~mocapflow.data.table.Table`: marker, first and
        last frame, start time and duration (s), method (empty if left), estimated RMSE (``unit``),
        the markers it was filled from, and why a gap was left."""
        from mocapflow.data.table import Table

        return Table({"marker": self.labels[f.marker], "first_frame": f.start, "last_frame": f.stop - 1,
                      "start_s": self.start + f.start / self.rate, "duration_s": (f.stop - f.start) / self.rate,
                      "method": f.method, "error": f.error,
                      "from": " ".join(self.labels[d] for d in f.donors), "left_because": f.reason}
                     for f in self.fills)

    # ------------------------------------------------------------------ filters (mocapflow.analysis.filters)
    @property
    def samples(self) -> np.ndarray:
        """The positions ``(N, M, 3)``: what the filters of :mod:`mocapflow.analysis.filters` filter."""
        return self.positions

    def with_samples(self, samples, rate: float | None = None) -> "Markers":
        """These markers with new positions: at the same rate they keep residuals and fill flags; at
        another ``rate`` (a resampling) those are dropped.

        Parameters
        ----------
        samples : array_like, shape (N, M, 3)
            The new positions.
        rate : float, optional
            Their rate in Hz; ``None`` keeps this rate.

        Returns
        -------
        Markers
        """
        if rate is None or float(rate) == self.rate:
            return Markers(self.labels, samples, self.rate, self.start, self.unit, residuals=self.residuals,
                           descriptions=self.descriptions, up_axis=self.up_axis, filled=self.filled,
                           fills=self.fills)
        return Markers(self.labels, samples, rate, self.start, self.unit, descriptions=self.descriptions,
                       up_axis=self.up_axis)

    def resample(self, rate: float, method: str = "linear") -> "Markers":
        """Every marker at ``rate`` Hz over the same span (NaN gaps stay NaN).

        Parameters
        ----------
        rate : float
            The new rate in Hz.
        method : str
            Interpolation between samples: ``"linear"``, ``"cubic"`` or ``"nearest"``.

        Returns
        -------
        Markers
        """
        if self.n_frames < 2:
            raise ParameterError("cannot resample fewer than 2 frames")
        cols = [self[i].resample(rate, method).values for i in range(self.n_markers)]
        n = cols[0].shape[0] if cols else int(np.floor(self.duration * rate + 1e-9)) + 1
        out = np.stack(cols, axis=1) if cols else np.zeros((n, 0, 3))
        return self._with(out, rate=float(rate))

    def _repr_html_(self) -> str:
        """The notebook display: a summary and a small time plot (:func:`mocapflow.display.html`)."""
        from mocapflow.display import html

        return html(self)

    def show(self, *, max_points: int = 1000, height: int = 360):
        """An interactive notebook view: the 3D player and a time plot on one time cursor (:func:`mocapflow.show`).

        Parameters
        ----------
        max_points : int, keyword-only
            At most this many frames are sent (evenly spaced, first and last kept).
        height : int, keyword-only
            Height of the view in pixels (120 to 2000).

        Returns
        -------
        MocapflowWidget
        """
        from mocapflow.display.widget import show

        return show(self, max_points=max_points, height=height)

    # ------------------------------------------------------------------ interop
    def to_array(self) -> np.ndarray:
        """A copy of the positions, shape ``(frames, markers, 3)`` in ``unit``, NaN where missing."""
        return self.positions.copy()

    @classmethod
    def from_array(cls, positions, *, rate: float, labels=None, start: float = 0.0, unit: str = "",
                   up_axis: str | None = None) -> "Markers":
        """Markers from a ``(frames, markers, 3)`` array (NaN where missing), e.g. another tool's.

        Parameters
        ----------
        positions : array_like, shape (N, M, 3)
        rate : float
            Hz.
        labels : list of str, optional
            One per marker (default ``"M0"``, ``"M1"``...).
        start, unit, up_axis
            As in :class:`Markers`.
        """
        positions = float_array(positions, name="positions")
        if positions.ndim != 3 or positions.shape[2] != 3:
            raise ParameterError(f"positions must have shape (frames, markers, 3); got {positions.shape}")
        if labels is None:
            labels = [f"M{i}" for i in range(positions.shape[1])]
        labels = unique_names(labels, what="marker labels")
        if len(labels) != positions.shape[1]:
            raise ParameterError(f"labels must name the {positions.shape[1]} markers; got {len(labels)} labels")
        if np.isinf(positions).any():
            raise ParameterError("positions must be finite or NaN (missing); got infinite values")
        return cls(labels, positions.copy(), rate, start, unit, up_axis=up_axis)

    def to_xarray(self):
        """The positions as an :class:`xarray.DataArray` with dims ``("time", "marker", "axis")``.

        Coordinates: ``time`` (s), ``marker`` (labels), ``axis`` (``"x" "y" "z"``), and ``filled``
        (``("time", "marker")`` booleans, True where a sample was filled) when :attr:`filled` is set;
        attributes ``rate`` (Hz), ``unit`` and ``up_axis`` (``""`` when unknown). NaN kept. Needs xarray
        (optional: ``pip install "mocapflow[interop]"``); a :class:`ParameterError` says so when it is missing.
        """
        from mocapflow.display.optional import require

        xr = require("xarray", "Markers.to_xarray")
        coords = {"time": self.times, "marker": list(self.labels), "axis": ["x", "y", "z"]}
        if self.filled is not None:
            coords["filled"] = (("time", "marker"), self.filled.copy())
        return xr.DataArray(self.positions.copy(), dims=("time", "marker", "axis"), coords=coords,
                            attrs={"rate": self.rate, "unit": self.unit, "up_axis": self.up_axis or ""},
                            name="positions")

    def to_pandas(self):
        """The positions as a :class:`pandas.DataFrame` indexed by ``time`` (s): columns
        ``"<label>.x" ".y" ".z"`` per marker (NaN where missing), then a boolean ``"<label>.filled"``
        per marker when :attr:`filled` is set. ``attrs``: ``rate`` (Hz), ``unit``, ``up_axis`` and
        ``units`` (column to unit). Needs pandas (``pip install "mocapflow[interop]"``)."""
        from mocapflow.display.optional import require

        pd = require("pandas", "Markers.to_pandas")
        columns = [f"{label}.{axis}" for label in self.labels for axis in "xyz"]
        frame = pd.DataFrame(self.positions.reshape(self.n_frames, -1).copy(), columns=columns,
                             index=pd.Index(self.times, name="time"))
        if self.filled is not None:
            flags = pd.DataFrame(self.filled.copy(), columns=[f"{label}.filled" for label in self.labels],
                                 index=frame.index)
            frame = pd.concat([frame, flags], axis=1)
        frame.attrs.update(rate=self.rate, unit=self.unit, up_axis=self.up_axis or "",
                           units={c: self.unit for c in columns})
        return frame

    def __repr__(self) -> str:
        return (f"Markers({self.n_markers} markers, {self.n_frames} frames @ {self.rate:g} Hz, "
                f"unit={self.unit!r}, up={self.up_axis or '?'}, {100 * self.nan_fraction:.1f}% missing)")

"""Analogs: named scalar channels (forces, EMG...) at their own rate."""

from __future__ import annotations

import numpy as np

from mocapflow.data.checks import float_array, rate_hz
from mocapflow.data.channel import ScalarChannel
from mocapflow.data.registry import register_type
from mocapflow.errors import ParameterError, UnknownNameError

__all__ = ["Analogs"]


@register_type("mocapflow.Analogs", "Named analog channels (N, C) at one rate, scaled to physical units")
class Analogs:
    """Analog signals sampled at ``rate`` Hz.

    Parameters
    ----------
    labels : list of str, length C
    values : array_like, shape (N, C)
        Physical values (offsets and scales already applied).
    rate : float
        Hz (may differ from the point rate, not necessarily an integer multiple).
    start : float, default 0
        Time of the first sample (s).
    units : list of str, optional
    """

    def __init__(self, labels, values, rate: float, start: float = 0.0, units=None,
                 descriptions=None) -> None:
        labels = [str(x) for x in labels]
        values = float_array(values, name="analog values")
        if values.ndim != 2 or values.shape[1] != len(labels):
            raise ParameterError(f"analog values must have shape (N, {len(labels)}); got {values.shape}")
        rate = rate_hz(rate)
        self.labels = labels
        self.values = values
        self.rate = rate
        self.start = float(start)
        self.units = [str(u) for u in units] if units is not None else [""] * len(labels)
        if len(self.units) != len(labels):
            raise ParameterError(f"units must name one unit per channel ({len(labels)}); got {len(self.units)}")
        self.descriptions = list(descriptions) if descriptions is not None else [""] * len(labels)

    @property
    def n_samples(self) -> int:
        """The number of samples ``N``."""
        return int(self.values.shape[0])

    def __len__(self) -> int:
        return self.n_samples

    @property
    def n_channels(self) -> int:
        """The number of analog channels ``C``."""
        return len(self.labels)

    @property
    def times(self) -> np.ndarray:
        """The time of each sample in seconds, shape ``(N,)``: ``start + i / rate``."""
        return self.start + np.arange(self.n_samples) / self.rate

    def index(self, label: str | int) -> int:
        """The column of channel ``label`` (or an integer index); an unknown label raises
        :class:`~mocapflow.errors.UnknownNameError` naming the close labels.

        Parameters
        ----------
        label : str or int
            A channel's label, or its column.

        Returns
        -------
        int

        Raises
        ------
        UnknownNameError
            If there is no such label.
        """
        if isinstance(label, (int, np.integer)):
            return int(label)
        try:
            return self.labels.index(label)
        except ValueError:
            raise UnknownNameError("analog channel", label, self.labels) from None

    def __getitem__(self, label: str | int) -> ScalarChannel:
        i = self.index(label)
        return ScalarChannel(self.values[:, i], rate=self.rate, start=self.start, name=self.labels[i],
                             unit=self.units[i])

    @property
    def samples(self) -> np.ndarray:
        """The values ``(N, C)``: what the filters of :mod:`mocapflow.analysis.filters` filter."""
        return self.values

    def with_samples(self, samples, rate: float | None = None) -> "Analogs":
        """The same channels (labels, units, start) with new samples, at ``rate`` Hz if given.

        Parameters
        ----------
        samples : array_like, shape (N, C)
            The new values, a column per channel.
        rate : float, optional
            Their rate in Hz; ``None`` keeps this rate.

        Returns
        -------
        Analogs
        """
        return Analogs(self.labels, samples, self.rate if rate is None else rate, start=self.start,
                       units=self.units, descriptions=self.descriptions)

    # ------------------------------------------------------------------ interop
    def to_pandas(self):
        """The values as a :class:`pandas.DataFrame` indexed by ``time`` (s), one column per label
        (NaN kept); ``attrs``: ``rate`` (Hz) and ``units`` (label to unit). Needs pandas."""
        from mocapflow.display.optional import require

        pd = require("pandas", "Analogs.to_pandas")
        frame = pd.DataFrame(self.values.copy(), columns=list(self.labels), index=pd.Index(self.times, name="time"))
        frame.attrs.update(rate=self.rate, units=dict(zip(self.labels, self.units)))
        return frame

    def to_xarray(self):
        """The values as an :class:`xarray.DataArray` with dims ``("time", "channel")``: coordinates
        ``time`` (s), ``channel`` (labels) and ``unit`` (one per channel); ``attrs`` ``rate`` (Hz).
        Needs xarray."""
        from mocapflow.display.optional import require

        xr = require("xarray", "Analogs.to_xarray")
        return xr.DataArray(self.values.copy(), dims=("time", "channel"),
                            coords={"time": self.times, "channel": list(self.labels),
                                    "unit": ("channel", list(self.units))},
                            attrs={"rate": self.rate}, name="analogs")

    def _repr_html_(self) -> str:
        """The notebook display: a summary and a small time plot (:func:`mocapflow.display.html`)."""
        from mocapflow.display import html

        return html(self)

    def __repr__(self) -> str:
        return f"Analogs({self.n_channels} channels, {self.n_samples} samples @ {self.rate:g} Hz)"

"""Events: labelled instants (foot strikes, foot offs...) in seconds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocapflow.data.registry import register_type
from mocapflow.errors import ParameterError

__all__ = ["Event", "Events"]


@dataclass(frozen=True)
class Event:
    """One event: ``time`` (s), ``label`` (``"Foot Strike"``), ``context`` (``"Left"``), ``icon`` id."""

    time: float
    label: str
    context: str = ""
    icon: int = 0


@register_type("mocapflow.Events", "Labelled instants in seconds (foot strike, foot off...)")
class Events:
    """A time-sorted list of :class:`Event`."""

    def __init__(self, events=()) -> None:
        evs = []
        for e in events:
            if not isinstance(e, Event):
                e = Event(*e)
            if not np.isfinite(e.time):
                raise ParameterError(f"event time must be finite; got {e.time}")
            evs.append(e)
        self.events = sorted(evs, key=lambda e: e.time)

    def __len__(self) -> int:
        return len(self.events)

    def __iter__(self):
        return iter(self.events)

    def __getitem__(self, i: int) -> Event:
        return self.events[i]

    @property
    def times(self) -> np.ndarray:
        """The events' times in seconds, shape ``(E,)``, in time order."""
        return np.array([e.time for e in self.events], dtype=np.float64)

    def select(self, label: str | None = None, context: str | None = None) -> "Events":
        """The events with a given label and/or context, in time order.

        Parameters
        ----------
        label : str, optional
            ``"Foot Strike"``, ``"Foot Off"``...; ``None``: any.
        context : str, optional
            ``"Left"``, ``"Right"``...; ``None``: any.

        Returns
        -------
        Events
        """
        return Events(e for e in self.events if (label is None or e.label == label)
                      and (context is None or e.context == context))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Events) and self.events == other.events

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------------ interop
    def to_pandas(self):
        """The events as a :class:`pandas.DataFrame` indexed by ``time`` (s), in time order: columns
        ``label``, ``context`` and ``icon``. Needs pandas (``pip install "mocapflow[interop]"``)."""
        from mocapflow.display.optional import require

        pd = require("pandas", f"{type(self).__name__}.to_pandas")
        frame = pd.DataFrame({"label": [e.label for e in self], "context": [e.context for e in self],
                              "icon": np.array([e.icon for e in self], dtype=np.int64)},
                             index=pd.Index(self.times, name="time"))
        frame.attrs["units"] = {"time": "s"}
        return frame

    def to_xarray(self):
        """The events as an :class:`xarray.Dataset` along ``time`` (s): variables ``label``,
        ``context`` and ``icon``. Needs xarray."""
        from mocapflow.display.optional import require

        xr = require("xarray", f"{type(self).__name__}.to_xarray")
        ds = xr.Dataset({"label": ("time", [e.label for e in self]), "context": ("time", [e.context for e in self]),
                         "icon": ("time", np.array([e.icon for e in self], dtype=np.int64))},
                        coords={"time": self.times})
        ds["time"].attrs["unit"] = "s"
        return ds

    def _repr_html_(self) -> str:
        """The notebook display: a summary and the table of events (:func:`mocapflow.display.html`)."""
        from mocapflow.display import html

        return html(self)

    def __repr__(self) -> str:
        """``Events(3 from 0.5 to 1.2 s: Left Foot Strike ×2, Right Foot Off ×1)``."""
        if not self.events:
            return f"{type(self).__name__}(0)"
        counts: dict[str, int] = {}
        for e in self.events:
            key = f"{e.context} {e.label}".strip() or "unlabelled"
            counts[key] = counts.get(key, 0) + 1
        kinds = ", ".join(f"{k} ×{v}" for k, v in sorted(counts.items()))
        return (f"{type(self).__name__}({len(self)} from {self.events[0].time:.6g} to "
                f"{self.events[-1].time:.6g} s: {kinds})")

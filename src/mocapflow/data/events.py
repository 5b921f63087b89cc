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
        return np.array([e.time for e in self.events], dtype=np.float64)

    def select(self, label: str | None = None, context: str | None = None) -> "Events":
        return Events(e for e in self.events if (label is None or e.label == label)
                      and (context is None or e.context == context))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Events) and self.events == other.events

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Events({len(self)})"

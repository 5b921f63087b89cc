"""Recording: what one file holds (motion, markers, analogs, events, metadata), loaded lazily.

A recording opened lazily (``mocapflow.io.read(path, lazy=True)`` or
``mocapflow.io.open(path)``) has its ``metadata`` (the file's header: format,
rate, frame count, joint or marker names...) at once; the samples are parsed on
the first access to ``motion``, ``markers``, ``analogs`` or ``events``, by a
picklable ``loader`` (so an unloaded recording can be shipped to a worker).
"""

from __future__ import annotations

import copy
import threading
from typing import Any, Callable

from mocapflow.data.registry import register_type
from mocapflow.errors import ParameterError, UnknownNameError

__all__ = ["Recording", "Channels"]

_PARTS = ("motion", "markers", "analogs", "events", "channels")


class Channels(dict):
    """A recording's named channels (a dict): an unknown name raises
    :class:`~mocapflow.errors.UnknownNameError` (a ``KeyError``) naming the close ones.

    >>> Channels({"LKneeAngles": None})["LKneeAngle"]
    Traceback (most recent call last):
    ...
    mocapflow.errors.UnknownNameError: unknown channel 'LKneeAngle'; did you mean 'LKneeAngles'? (1 channel)
    """

    def __missing__(self, name):
        raise UnknownNameError("channel", name, list(self))


@register_type("mocapflow.Recording", "What a file holds: motion, markers, analogs, events and metadata")
class Recording:
    """A recording.

    Parameters
    ----------
    motion : Motion, optional
    markers : Markers, optional
    analogs : Analogs, optional
    events : Events, optional
    channels : dict of str -> Channel, optional
        Named channels of a table-like file (OpenSim MOT/STO, CSV).
    metadata : dict, optional
        At least ``format`` and ``path`` for a recording read from a file; readers add
        ``rate`` (Hz), ``n_frames``, ``unit``, ``first_frame``, ``up_axis`` with
        ``up_axis_source`` (one of :data:`mocapflow.data.axes.UP_AXIS_SOURCES`) and
        format-specific keys.
    loader : callable, optional
        ``loader() -> dict`` with any of the four parts; called once, on first access.
    """

    def __init__(self, motion=None, markers=None, analogs=None, events=None,
                 metadata: dict | None = None, loader: Callable[[], dict] | None = None,
                 channels: dict | None = None) -> None:
        from mocapflow.data.events import Events

        self._parts: dict[str, Any] = {"motion": motion, "markers": markers, "analogs": analogs,
                                       "events": events if events is not None else Events(),
                                       "channels": Channels(channels or {})}
        self.metadata: dict[str, Any] = dict(metadata or {})
        self._loader = loader
        self._lock = threading.Lock()

    def __getstate__(self):
        d = dict(self.__dict__)
        d.pop("_lock", None)
        return d

    def __setstate__(self, d):
        self.__dict__.update(d)
        self._lock = threading.Lock()

    @property
    def loaded(self) -> bool:
        """False until a lazy recording's samples have been parsed."""
        return self._loader is None

    def load(self) -> "Recording":
        """Parse the samples now (no-op when already loaded); returns ``self``."""
        if self._loader is None:
            return self
        with self._lock:
            if self._loader is not None:
                parts = self._loader()
                for k in _PARTS:
                    if parts.get(k) is not None:
                        self._parts[k] = Channels(parts[k]) if k == "channels" else parts[k]
                self.metadata.update(parts.get("metadata", {}))
                self._loader = None
        return self

    def _get(self, name: str):
        self.load()
        return self._parts[name]

    motion = property(lambda self: self._get("motion"), doc="The :class:`Motion`, or ``None``.")
    markers = property(lambda self: self._get("markers"), doc="The :class:`Markers`, or ``None``.")
    analogs = property(lambda self: self._get("analogs"), doc="The :class:`Analogs`, or ``None``.")
    events = property(lambda self: self._get("events"), doc="The :class:`Events` (possibly empty).")
    channels = property(lambda self: self._get("channels"),
                        doc="Named channels (a :class:`Channels` dict, possibly empty).")

    @property
    def up_axis(self) -> str | None:
        """The lab frame's vertical axis, ``"x"``, ``"y"`` or ``"z"`` (``metadata["up_axis"]``; a lazy
        recording whose header does not tell is loaded), else that of its motion or markers."""
        if "up_axis" not in self.metadata:
            self.load()
        if "up_axis" in self.metadata:
            return self.metadata["up_axis"]
        part = self._parts["motion"] if self._parts["motion"] is not None else self._parts["markers"]
        return getattr(part, "up_axis", None)

    def reoriented(self, up: str = "z") -> "Recording":
        """The recording in a lab frame whose vertical axis is ``up``: motion and markers turned
        (:meth:`Motion.reoriented`, :meth:`Markers.reoriented`); analogs, events and channels (model
        outputs are in segment or joint frames) as they are. ``metadata["up_axis_source"]`` keeps
        where the original axis came from and ``metadata["reoriented_from"]`` names it.

        Parameters
        ----------
        up : {"x", "y", "z"}
            The vertical axis of the new frame.

        Returns
        -------
        Recording
        """
        from mocapflow.data.axes import check_up_axis

        up = check_up_axis(up)
        current = self.up_axis
        parts = {k: self._parts[k] for k in _PARTS}
        for k in ("motion", "markers"):
            if parts[k] is not None:
                if parts[k].up_axis is None and current is not None:
                    parts[k] = copy.copy(parts[k])
                    parts[k].up_axis = current
                parts[k] = parts[k].reoriented(up)
        meta = dict(self.metadata, up_axis=up)
        if current is not None and current != up:
            meta["reoriented_from"] = current
        return Recording(metadata=meta, **parts)

    def replaced(self, **parts) -> "Recording":
        """A loaded copy with some parts replaced (``markers=``, ``analogs=``, ``motion=``, ``events=``,
        ``channels=``), the metadata kept.

        >>> Recording(metadata={"path": "a.c3d"}).replaced(analogs=None).path
        'a.c3d'
        """
        unknown = set(parts) - set(_PARTS)
        if unknown:
            raise ParameterError(f"a recording has no part {sorted(unknown)[0]!r}; parts: {list(_PARTS)}")
        self.load()
        return Recording(metadata=dict(self.metadata), **{k: parts.get(k, self._parts[k]) for k in _PARTS})

    @property
    def format(self) -> str:
        """The format's name the file was read as (``"c3d"``, ``"bvh"``...), ``""`` if unknown."""
        return str(self.metadata.get("format", ""))

    @property
    def path(self) -> str:
        """The file's path or URL, ``""`` for a recording made in memory."""
        return str(self.metadata.get("path", ""))

    @property
    def rate(self) -> float | None:
        """The frame rate the header announces (Hz), ``None`` if it does not say."""
        return self.metadata.get("rate")

    @property
    def n_frames(self) -> int | None:
        """The number of frames the header announces, ``None`` if it does not say."""
        return self.metadata.get("n_frames")

    def _repr_html_(self) -> str:
        """The notebook display: a summary and a small time plot (the samples are not read for it) (:func:`mocapflow.display.html`)."""
        from mocapflow.display import html

        return html(self)

    def show(self, *, max_points: int = 1000, height: int = 360):
        """An interactive notebook view: its motion or markers in the 3D player beside a time plot
        (:func:`mocapflow.show`).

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

    def __repr__(self) -> str:
        have = ", ".join(k for k in _PARTS if (self._parts.get(k) if k in ("channels", "events")
                                               else self._parts.get(k) is not None)) if self.loaded else "not loaded"
        return f"Recording(format={self.format!r}, path={self.path!r}, {have})"

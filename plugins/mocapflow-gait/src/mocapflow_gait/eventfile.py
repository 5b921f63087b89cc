"""The ``.gaitevents`` file format: a header line ``time_s,side,event`` then one event per line.

Reading gives a :class:`~mocapflow.data.recording.Recording` whose ``events`` are
:class:`GaitEvents`; writing takes a recording (or events) and writes atomically.
"""

from __future__ import annotations

from pathlib import Path

from mocapflow.atomic import atomic_write
from mocapflow.data.events import Event, Events
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError
from mocapflow.io import Format
from mocapflow_gait.detect import GaitEvents

HEADER = "time_s,side,event"
"""The first line of a ``.gaitevents`` file."""
_ICONS = {"Foot Strike": 1, "Foot Off": 2}


def sniff(head: bytes) -> bool:
    """Whether the first bytes of a file are a ``.gaitevents`` header.

    Parameters
    ----------
    head : bytes
        The file's first bytes.

    Returns
    -------
    bool
    """
    return head.lstrip(b"\xef\xbb\xbf").split(b"\n", 1)[0].strip() == HEADER.encode()


def read(path: str, **_: object) -> Recording:
    """A recording whose ``events`` are the file's :class:`GaitEvents` (s); a bad line is a ``FormatError``.

    Parameters
    ----------
    path : str
        A ``.gaitevents`` file.

    Returns
    -------
    Recording

    Raises
    ------
    FormatError
        Naming a line that cannot be read.
    """
    text = Path(path).read_text(encoding="utf-8-sig")
    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        raise FormatError(f"expected the header line {HEADER!r}", path, line=1)
    events = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = [p.strip() for p in line.split(",")]
        if len(parts) != 3:
            raise FormatError(f"expected 3 comma-separated fields, got {len(parts)}", path, line=n)
        try:
            t = float(parts[0])
        except ValueError:
            raise FormatError(f"time {parts[0]!r} is not a number", path, line=n) from None
        if parts[1] not in ("Left", "Right", ""):
            raise FormatError(f"side must be Left or Right, got {parts[1]!r}", path, line=n)
        events.append(Event(t, parts[2], parts[1], _ICONS.get(parts[2], 0)))
    return Recording(events=GaitEvents(events), metadata={"format": "gaitevents", "path": str(path),
                                                           "n_events": len(events)})


def write(recording: Recording | Events, path: str, **_: object) -> None:
    """Write the events of ``recording`` (or ``events``) as a ``.gaitevents`` file, atomically.

    Parameters
    ----------
    recording : Recording or Events
        Whose events to write.
    path : str
        The file to write.
    """
    events = recording if isinstance(recording, Events) else recording.events
    with atomic_write(path, "w") as fh:
        fh.write(HEADER + "\n")
        for e in events:
            fh.write(f"{e.time:.6f},{e.context},{e.label}\n")


FORMAT = Format("gaitevents", (".gaitevents",), read, write, None, sniff,
                "Gait events: time_s,side,event lines (mocapflow-gait)")
"""The format as the plug-in registers it (``.gaitevents``)."""

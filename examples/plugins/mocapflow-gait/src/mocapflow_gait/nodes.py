"""The plug-in's nodes: thin wrappers over :mod:`mocapflow_gait.detect`.

They are declared with ``register=False``: the plug-in's ``register`` function adds
them through the registry, which records the plug-in as their origin.
"""

from __future__ import annotations

from typing import Annotated, Literal

from mocapflow.data.events import Events
from mocapflow.data.markers import Markers
from mocapflow.data.motion import Motion
from mocapflow.data.table import Table
from mocapflow.flow import Doc, Range, node
from mocapflow_gait.detect import GaitEvents, detect_from_markers, detect_from_motion, gait_parameters


@node("gait.detect_events", category="gait", title="Gait events (skeleton)", register=False)
def detect_events(motion: Motion, left_heel: str = "LeftFoot", left_toe: str = "LeftToeBase",
                  right_heel: str = "RightFoot", right_toe: str = "RightToeBase",
                  up: Literal["x", "y", "z"] = "y",
                  min_interval_s: Annotated[float, Range(0.05, 5), Doc("shortest time between two strikes")] = 0.5
                  ) -> GaitEvents:
    """Heel strikes and toe offs of an overground walk (Zeni et al. 2008, coordinate method): the
    ankle's forward position relative to the root peaks at heel strike, the toe's is lowest at
    toe off. Joint names default to the CMU skeleton's."""
    return detect_from_motion(motion, left_heel, left_toe, right_heel, right_toe, up, min_interval_s)


@node("gait.detect_events_markers", category="gait", title="Gait events (markers)", register=False)
def detect_events_markers(markers: Markers,
                          sacrum: Annotated[str, Doc("a marker, or A+B for the midpoint of two")] = "LPSI+RPSI",
                          left_heel: str = "LHEE",
                          left_toe: str = "LTOE", right_heel: str = "RHEE", right_toe: str = "RTOE",
                          up: Literal["x", "y", "z"] = "z",
                          min_interval_s: Annotated[float, Range(0.05, 5)] = 0.5) -> GaitEvents:
    """Heel strikes and toe offs from heel, toe and sacrum markers (Zeni et al. 2008); marker
    names default to Plug-in Gait's (the sacrum as the midpoint of LPSI and RPSI)."""
    return detect_from_markers(markers, sacrum, left_heel, left_toe, right_heel, right_toe, up, min_interval_s)


@node("gait.parameters", category="gait", title="Gait parameters", register=False)
def parameters(events: Events) -> Table:
    """Stride time, cadence and stance share per side, from foot strikes and foot offs."""
    return gait_parameters(events)


@node("gait.events_table", category="gait", title="Events as table", register=False)
def events_table(events: GaitEvents) -> Table:
    """One row per event (time in seconds, side, event), for the results table sink."""
    return events.to_table()

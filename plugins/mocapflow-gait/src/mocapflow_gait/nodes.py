"""The plug-in's nodes: thin wrappers over :mod:`mocapflow_gait.detect`.

They are declared with ``register=False``: the plug-in's ``register`` function adds
them through the registry, which records the plug-in as their origin.
"""

from __future__ import annotations

from typing import Annotated, Literal

from mocapflow.data.events import Events
from mocapflow.data.markers import Markers
from mocapflow.data.motion import Motion
from mocapflow.data.recording import Recording
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, JobContext, Range, node
from mocapflow_gait.detect import GaitEvents, detect_from_markers, detect_from_motion, gait_parameters
from mocapflow_gait.markersets import ROLES, resolve_roles

_METHOD = "refined: strikes at the heel's deceleration peak after Zeni's; zeni: Zeni's coordinate method"


@node("gait.detect_events", category="gait", title="Gait events (skeleton)", register=False)
def detect_events(motion: Annotated[Motion, Doc("a skeleton motion of an overground walk")],
                  left_heel: Annotated[str, Doc("the left heel's joint")] = "LeftFoot",
                  left_toe: Annotated[str, Doc("the left toe's joint")] = "LeftToeBase",
                  right_heel: Annotated[str, Doc("the right heel's joint")] = "RightFoot",
                  right_toe: Annotated[str, Doc("the right toe's joint")] = "RightToeBase",
                  up: Annotated[Literal["auto", "x", "y", "z"], Doc("vertical axis; auto: the motion's own, "
                                                                    "else y")] = "auto",
                  min_interval_s: Annotated[float, Range(0.05, 5), Doc("shortest time between two strikes")] = 0.5,
                  method: Annotated[Literal["refined", "zeni"], Doc(_METHOD)] = "refined") -> GaitEvents:
    """Heel strikes and toe offs of an overground walk (Zeni et al. 2008, coordinate method): the
    ankle's forward position relative to the root peaks just before heel strike, the toe's is lowest
    at toe off. Joint names default to the CMU skeleton's."""
    return detect_from_motion(motion, left_heel=left_heel, left_toe=left_toe, right_heel=right_heel,
                              right_toe=right_toe, up=up, min_interval_s=min_interval_s, method=method)


@node("gait.detect_events_markers", category="gait", title="Gait events (markers)", register=False)
def detect_events_markers(markers: Annotated[Markers | Recording,
                                             Doc("markers, or a recording (then its force plates time the events)")],
                          ctx: JobContext = None,  # type: ignore[assignment]
                          sacrum: Annotated[str, Doc("a marker, A+B for the midpoint of two, or auto: SACR, "
                                                     "else LPSI+RPSI, else the pelvis markers")] = "auto",
                          left_heel: Annotated[str, Doc("auto: LHEE, L.Heel, L_FCC...")] = "auto",
                          left_toe: Annotated[str, Doc("auto: LTOE, L.Toe, L_FM2...")] = "auto",
                          right_heel: Annotated[str, Doc("auto: RHEE, R.Heel, R_FCC...")] = "auto",
                          right_toe: Annotated[str, Doc("auto: RTOE, R.Toe, R_FM2...")] = "auto",
                          up: Annotated[Literal["auto", "x", "y", "z"],
                                        Doc("vertical axis; auto: the recording's own")] = "auto",
                          min_interval_s: Annotated[float, Range(0.05, 5), Doc("shortest time between two strikes")]
                          = 0.5,
                          method: Annotated[Literal["refined", "zeni"], Doc(_METHOD)] = "refined") -> GaitEvents:
    """Heel strikes and toe offs from heel, toe and sacrum markers (Zeni et al. 2008, strikes timed by
    the heel's deceleration). Markers default to what the file has (Plug-in Gait, Helen Hayes, CODA,
    Qualisys, BTS names); gaps at the ends of the trial are trimmed. Given a whole recording, its force
    plates time the events where a foot loads or unloads one, and the foot's other events by its pattern
    there. The markers "auto" chose are said in the run's log (``markers auto chose: sacrum LPSI+RPSI,
    left_heel LHEE, ...``)."""
    analogs = None
    if isinstance(markers, Recording):
        analogs = markers.analogs
        if markers.markers is None:
            raise ParameterError(f"Gait events: {markers.metadata.get('path', 'the recording')} holds no markers")
        markers = markers.markers
    given = {"sacrum": sacrum, "left_heel": left_heel, "left_toe": left_toe, "right_heel": right_heel,
             "right_toe": right_toe}
    roles = resolve_roles(markers, **given)
    chosen = [f"{role} {roles[role]}" for role in ROLES if given[role] in (None, "", "auto")]
    if ctx is not None and chosen:
        ctx.log.info("markers auto chose: " + ", ".join(chosen))
    return detect_from_markers(markers, up=up, min_interval_s=min_interval_s, method=method, analogs=analogs,
                               **roles)


@node("gait.parameters", category="gait", title="Gait parameters", register=False)
def parameters(events: Annotated[Events, Doc("foot events of a walk")]) -> Table:
    """Stride time, cadence and stance share per side, from foot strikes and foot offs."""
    return gait_parameters(events)


@node("gait.events_table", category="gait", title="Events as table", register=False)
def events_table(events: Annotated[GaitEvents, Doc("foot events (the output of Gait events)")]) -> Table:
    """One row per event (time in seconds, side, event), for the results table sink."""
    return events.to_table()

"""mocapflow-gait: gait events (heel strike, toe off) for mocapflow.

``register`` is the plug-in's entry point (group ``mocapflow.plugins``); it adds
the :class:`GaitEvents` type, the nodes, the ``.gaitevents`` format and the
events visualiser.
"""

from __future__ import annotations

from pathlib import Path

from mocapflow_gait.detect import GaitEvents, detect_from_markers, detect_from_motion, gait_parameters
from mocapflow_gait.session import GaitSession, analyse

__all__ = ["GaitEvents", "GaitSession", "analyse", "detect_from_motion", "detect_from_markers", "gait_parameters", "register"]
__version__ = "0.1.0"


def register(registry) -> None:
    """Add this plug-in's type, nodes, file format and visualiser to mocapflow."""
    from mocapflow_gait import eventfile, nodes

    registry.add_type(GaitEvents, "gait.GaitEvents", "Foot strikes and foot offs per side, in seconds")
    for node in (nodes.detect_events, nodes.detect_events_markers, nodes.parameters, nodes.events_table):
        registry.add_node(node)
    registry.add_format(eventfile.FORMAT)
    registry.add_visualiser("gait.events", ["gait.GaitEvents", "mocapflow.Events"],
                            Path(__file__).parent / "web" / "events.js", title="Gait events")

"""mocapflow-gait: gait events (heel strike, toe off) for mocapflow.

``register`` is the plug-in's entry point (group ``mocapflow.plugins``); it adds
the :class:`GaitEvents` type, the nodes, the ``.gaitevents`` format and the
events visualiser. :func:`analyse` (a session of walks, :mod:`mocapflow_gait.session`)
is imported on first use: it brings pandas, which neither ``register`` (run in every
process that builds a registry) nor the ``mocapflow gait`` sub-command's parser needs.
"""

from __future__ import annotations

from pathlib import Path

from mocapflow_gait.detect import GaitEvents, detect_from_markers, detect_from_motion, gait_parameters

__all__ = ["GaitEvents", "GaitSession", "analyse", "detect_from_motion", "detect_from_markers", "gait_parameters", "register"]
__version__ = "0.1.0"


def __getattr__(name: str):
    if name in ("analyse", "GaitSession"):
        from mocapflow_gait import session

        return getattr(session, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def register(registry) -> None:
    """Add this plug-in's type, nodes, file format and visualiser to mocapflow."""
    from mocapflow_gait import eventfile, nodes

    registry.add_type(GaitEvents, "gait.GaitEvents", "Foot strikes and foot offs per side, in seconds")
    for node in (nodes.detect_events, nodes.detect_events_markers, nodes.parameters, nodes.events_table):
        registry.add_node(node)
    registry.add_format(eventfile.FORMAT)
    registry.add_visualiser("gait.events", ["gait.GaitEvents", "mocapflow.Events"],
                            Path(__file__).parent / "web" / "events.js", title="Gait events")

"""mocapflow-gait: gait events (heel strike, toe off) and the analysis of a session of walks for mocapflow.

``register`` is the plug-in's entry point (group ``mocapflow.plugins``); it adds
the types (:class:`GaitEvents`; a trial and a session on their way through the session
nodes), the nodes, the ``.gaitevents`` format and the events and cycles visualisers.
:func:`analyse` (a session of walks, :mod:`mocapflow_gait.session`), :func:`write_report`
(:mod:`mocapflow_gait.report`), :class:`Reference` and :func:`gait_scores`
(:mod:`mocapflow_gait.reference`) are imported on first use: they bring pandas, which neither
``register`` (run in every process that builds a registry) nor the ``mocapflow gait``
sub-command's parser needs.
"""

from __future__ import annotations

from pathlib import Path

from mocapflow_gait.detect import GaitEvents, detect_from_markers, detect_from_motion, gait_parameters
from mocapflow_gait.model import GaitSession

__all__ = ["GaitEvents", "GaitSession", "analyse", "write_report", "Reference", "gait_scores", "detect_from_motion",
           "detect_from_markers", "gait_parameters", "register"]
__version__ = "0.1.0"

_LAZY = {"analyse": "session", "write_report": "report", "Reference": "reference", "gait_scores": "reference"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"mocapflow_gait.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def register(registry) -> None:
    """Add this plug-in's types, nodes, file format and visualisers to mocapflow.

    Parameters
    ----------
    registry : PluginRegistry
        mocapflow's registry for this plug-in (:class:`mocapflow.plugins.PluginRegistry`).
    """
    from mocapflow_gait import eventfile, model, nodes, session_nodes

    registry.add_type(GaitEvents, "gait.GaitEvents", "Foot strikes and foot offs per side, in seconds")
    registry.add_type(model.GaitTrial, "gait.GaitTrial", "One walking trial: its foot events, cycles and "
                      "normalised curves")
    registry.add_type(model.GaitSession, "gait.GaitSession", "A session of walks: cycles normalised to 0-100 %, "
                      "spatiotemporal parameters, their mean and SD per side")
    for node in (nodes.detect_events, nodes.detect_events_markers, nodes.parameters, nodes.events_table,
                 *session_nodes.NODES):
        registry.add_node(node)
    registry.add_format(eventfile.FORMAT)
    web = Path(__file__).parent / "web"
    registry.add_visualiser("gait.events", ["gait.GaitEvents", "mocapflow.Events", "gait.GaitTrial"],
                            web / "events.js", title="Gait events")
    registry.add_visualiser("gait.cycles", ["gait.GaitSession"], web / "cycles.js", title="Gait cycles")

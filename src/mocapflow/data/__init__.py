"""The data layer: channels, skeletons, motions, markers, analogs and recordings.

The data-type registry (:mod:`mocapflow.data.registry`, a view of a
:class:`mocapflow.registry.Registry`) gives each type a stable name, a parent and a
description, for pins, saved graphs and plug-ins.
"""

from mocapflow.data.registry import DataType, TypeRegistry, register_type
from mocapflow.data.channel import Channel, QuaternionChannel, ScalarChannel, VectorChannel
from mocapflow.data.skeleton import EndSite, Skeleton
from mocapflow.data.motion import Motion
from mocapflow.data.markers import Markers
from mocapflow.data.analogs import Analogs
from mocapflow.data.events import Event, Events
from mocapflow.data.recording import Recording

__all__ = ["DataType", "TypeRegistry", "register_type", "Channel", "QuaternionChannel",
           "ScalarChannel", "VectorChannel", "Skeleton", "EndSite", "Motion", "Markers", "Analogs",
           "Event", "Events", "Recording"]

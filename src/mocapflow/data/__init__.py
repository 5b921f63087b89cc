"""The data layer: channels, skeletons, motions, markers, analogs and recordings.

The data-type registry (:mod:`mocapflow.data.registry`) gives each type a stable
name, a parent and a description, for pins, saved graphs and plug-ins.
"""

from mocapflow.data.registry import DataType, TypeRegistry, register_type, types

__all__ = ["DataType", "TypeRegistry", "register_type", "types"]

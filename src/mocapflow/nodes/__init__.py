"""The built-in node library: thin wrappers over the library layers, one module per theme.

Importing this package registers every node in
:data:`mocapflow.flow.default_catalog` (``Catalog.load_builtin`` does it for the
CLI and the server). Node ids are stable (``mocapflow.<theme>.<name>``): saved
graphs refer to them. Each node's docstring is what the editor shows.

Most processors take and return a :class:`~mocapflow.data.Motion`: its joints
are the batch axis of the quaternion maths, so one node call handles one joint
(after *Select joints*) or a whole skeleton alike. Nodes that a parameter sweep
drives take an optional ``params`` pin (:class:`~mocapflow.data.params.Params`)
whose entries replace settings of the same name.
"""

from mocapflow.nodes import (codec, convert, lifting, measures, noise, select, sinks, smoothing,  # noqa: F401
                             sources)

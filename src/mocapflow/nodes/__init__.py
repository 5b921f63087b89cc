"""The built-in node library: thin wrappers over the library layers, one module per theme.

:func:`register_builtins` registers every node of the modules imported below into a
registry (``mocapflow.session`` does it for every registry it makes; importing a module
also registers its nodes into the default registry, as ``@node`` does). Node ids are
stable (``mocapflow.<theme>.<name>``): saved
graphs refer to them. Each node's docstring is what the editor shows.

Most processors take and return a :class:`~mocapflow.data.Motion`: its joints
are the batch axis of the quaternion maths, so one node call handles one joint
(after *Select joints*) or a whole skeleton alike. Nodes that a parameter sweep
drives take an optional ``params`` pin (:class:`~mocapflow.data.params.Params`)
whose entries replace settings of the same name.
"""

from mocapflow.nodes import (codec, conditioning, convert, lifting, measures, noise, select, sinks,  # noqa: F401
                             smoothing, sources)


def register_builtins(registry) -> None:
    """Register the nodes of every module of this package imported above into ``registry``
    (a :class:`mocapflow.registry.Registry`), as origin ``"mocapflow"``.

    Parameters
    ----------
    registry : Registry
        Where to register them.
    """
    from types import ModuleType

    from mocapflow.flow.catalog import Catalog, specs_in

    catalog = Catalog(registry)
    modules = [m for m in globals().values() if isinstance(m, ModuleType) and m.__name__.startswith(f"{__name__}.")]
    for module in modules:
        for spec in specs_in(module):
            catalog.register(spec)

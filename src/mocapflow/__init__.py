"""mocapflow: an extensible workbench for processing motion-capture data.

Layers (each depends only on those listed before it):
``quaternion`` → ``lifting`` → ``analysis`` → ``data`` → ``io`` → ``flow`` →
``nodes`` → ``plugins`` → ``session`` → ``server``/``cli``. See ``docs/architecture.md``.

The process's default registry (:func:`mocapflow.registry.default_registry`) is made by
:func:`mocapflow.session.registry_for`, installed here so that the lower layers never import it;
:func:`open_registry` makes another one.
"""

from mocapflow import registry as _registry

__version__ = "0.1.0"


def _registry_for(recipe):
    from mocapflow.session import registry_for

    return registry_for(recipe)


_registry.install_builder(_registry_for)


def open_registry(*, plugins=None, modules=()):
    """A new, independent registry: built-ins, the named plug-ins (``None``: all) and node modules
    (see :func:`mocapflow.session.open_registry`).

    Parameters
    ----------
    plugins : iterable of str, optional, keyword-only
        Entry-point names of the installed plug-ins to load; ``None`` loads all.
    modules : iterable of str, keyword-only
        Dotted names of modules whose ``@node`` functions are added (as ``mocapflow run --import``).

    Returns
    -------
    Registry
    """
    from mocapflow.session import open_registry as _open

    return _open(plugins=plugins, modules=modules)


def default_registry():
    """The process's default registry (see :func:`mocapflow.registry.default_registry`)."""
    return _registry.default_registry()


def show(obj, *, result=None, max_points: int = 1000, height: int = 360):
    """An interactive notebook view of ``obj`` (displayed when it is a cell's value).

    Parameters
    ----------
    obj : Motion, Markers, Recording, Channel, Analogs, Events or Graph
        A motion, markers or a recording holding them: the workbench's 3D player beside a time plot;
        a channel or analogs: a time plot; a graph: drawn read-only; events: their table.
    result : RunResult, optional
        For a graph: a run of it, whose per-node states the nodes show.
    max_points : int
        At most this many frames are sent (evenly spaced), default 1000.
    height : int
        Height of the view in pixels, 120 to 2000.

    Returns
    -------
    MocapflowWidget or IPython.display.HTML
        The widget (``widget.time``: the time cursor in seconds, synced both ways), or the events' table.

    See Also
    --------
    mocapflow.display.widget.show : what this calls, with the errors it raises.
    """
    from mocapflow.display.widget import show as _show

    return _show(obj, result=result, max_points=max_points, height=height)

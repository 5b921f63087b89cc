"""Optional packages of the notebook helpers (pandas, pyarrow, xarray), imported on first use.

mocapflow does not require them; a conversion that needs one that is missing raises a one-line
:class:`~mocapflow.errors.ParameterError` naming the package and the extra that installs it
(``pip install "mocapflow[interop]"``), as the Parquet writer of :class:`~mocapflow.data.table.Table`
does for pyarrow.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from mocapflow.errors import ParameterError

__all__ = ["require"]


def require(module: str, what: str) -> ModuleType:
    """Import an optional dependency, or say which extra installs it.

    Parameters
    ----------
    module : str
        ``"pandas"``, ``"pyarrow"`` or ``"xarray"``.
    what : str
        The method asking, named in the message.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    ParameterError
        If it is not installed.

    Examples
    --------
    >>> require("no_such_package_xyz", "Table.to_x")
    Traceback (most recent call last):
    ...
    mocapflow.errors.ParameterError: Table.to_x needs no_such_package_xyz, which is not installed: \
pip install no_such_package_xyz (or pip install "mocapflow[interop]")
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        package = module.split(".")[0]
        raise ParameterError(f"{what} needs {package}, which is not installed: pip install {package} "
                             '(or pip install "mocapflow[interop]")') from None

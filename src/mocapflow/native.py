"""The compiled kernel ``mocapflow._native`` (``native/``, Rust) and how to call it.

Functions with a ``backend`` argument (:func:`mocapflow.lifting.forward`,
:func:`mocapflow.quaternion.control_points`, …) pick their implementation here:
``"native"`` is the kernel, ``"numpy"`` the readable reference next to each function,
``"auto"`` (default) the kernel when it is importable, else numpy. Both give the same
results to 1e-12. The kernel uses all cores unless the environment variable
``MOCAPFLOW_THREADS`` (read at each call) sets a number of threads (``1``: the calling
thread only).
"""

from __future__ import annotations

import os

from mocapflow.errors import ParameterError

try:  # built by maturin with the package
    from mocapflow import _native as kernel
except ImportError:  # pragma: no cover - only when the extension was not built
    kernel = None
    # installed without a Rust toolchain (build_backend/mocapflow_build.py) or never built: say so once
    import warnings

    warnings.warn("mocapflow._native (the Rust kernel) is not built: the numpy reference is used (same "
                  "results, slower); install Rust and reinstall mocapflow to build it", RuntimeWarning, stacklevel=2)

BACKENDS = ("auto", "native", "numpy")
"""The values of a ``backend`` argument."""


def use_native(backend: str) -> bool:
    """Whether ``backend`` selects the kernel; raise :class:`ParameterError` for an unknown
    name, or for ``"native"`` when the kernel is not built.

    Parameters
    ----------
    backend : {"auto", "native", "numpy"}
        The backend asked for (:data:`BACKENDS`).

    Returns
    -------
    bool

    Raises
    ------
    ParameterError
        An unknown backend, or ``"native"`` without the kernel.
    """
    if backend not in BACKENDS:
        raise ParameterError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "native" and kernel is None:
        raise ParameterError("backend='native' needs the compiled extension mocapflow._native, "
                             "which is not built; reinstall with `pip install -e .`")
    return backend != "numpy" and kernel is not None


def threads() -> int:
    """Kernel threads from ``MOCAPFLOW_THREADS`` (0 or unset: all cores)."""
    try:
        return max(0, int(os.environ.get("MOCAPFLOW_THREADS", "0") or 0))
    except ValueError:
        raise ParameterError("MOCAPFLOW_THREADS must be a whole number of threads, got "
                             f"{os.environ['MOCAPFLOW_THREADS']!r}") from None

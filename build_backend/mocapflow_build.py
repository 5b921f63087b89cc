"""mocapflow's PEP 517 build backend: maturin when a Rust toolchain is there, else a pure-Python build.

``pyproject.toml`` names this module (``build-backend = "mocapflow_build"``, ``backend-path =
["build_backend"]``). Every hook goes to ``maturin`` (the Rust kernel ``mocapflow._native`` compiled
into the wheel) when ``cargo`` is on ``PATH``; without it maturin would fail (or try to download a
toolchain), so the hooks go to ``setuptools.build_meta`` instead, which packs the same Python
package (``[tool.setuptools]`` in ``pyproject.toml`` lists its data) without the kernel, and a
warning says so. At run time ``mocapflow.native`` finds no kernel, warns once, and every function
with a ``backend`` argument runs its numpy reference (same results to 1e-12, slower).

``MOCAPFLOW_NO_NATIVE=1`` forces the pure-Python build even with cargo present (how the fallback is
tested on a machine that has Rust). Written by hand because no packaging tool offers "compile if
you can": it is a dozen lines of dispatch over the two standard backends.
"""

from __future__ import annotations

import os
import shutil
import sys

__all__ = ["build_wheel", "build_sdist", "build_editable", "get_requires_for_build_wheel",
           "get_requires_for_build_sdist", "get_requires_for_build_editable", "prepare_metadata_for_build_wheel",
           "prepare_metadata_for_build_editable", "native"]

WARNING = ("mocapflow: no Rust toolchain (cargo) on PATH, building without the compiled kernel "
           "mocapflow._native; the numpy reference will be used (same results, slower). Install Rust "
           "(rustup) and reinstall mocapflow to get the kernel.")


def native() -> bool:
    """Whether this build compiles the kernel: ``cargo`` on ``PATH`` and ``MOCAPFLOW_NO_NATIVE`` unset."""
    return shutil.which("cargo") is not None and os.environ.get("MOCAPFLOW_NO_NATIVE", "") in ("", "0")


def _backend():
    if native():
        import maturin

        return maturin
    print(WARNING, file=sys.stderr)
    import setuptools.build_meta

    return setuptools.build_meta


def _hook(name: str):
    def call(*args, **kwargs):
        return getattr(_backend(), name)(*args, **kwargs)

    call.__name__ = name
    call.__doc__ = f"PEP 517 ``{name}``: maturin's, or setuptools' without a Rust toolchain."
    return call


build_wheel = _hook("build_wheel")
build_sdist = _hook("build_sdist")
build_editable = _hook("build_editable")
get_requires_for_build_sdist = _hook("get_requires_for_build_sdist")
prepare_metadata_for_build_wheel = _hook("prepare_metadata_for_build_wheel")
prepare_metadata_for_build_editable = _hook("prepare_metadata_for_build_editable")


def get_requires_for_build_wheel(config_settings=None):
    """What the chosen backend needs besides ``build-system.requires``."""
    return list(_backend().get_requires_for_build_wheel(config_settings))


def get_requires_for_build_editable(config_settings=None):
    """As :func:`get_requires_for_build_wheel`, for an editable install."""
    return list(_backend().get_requires_for_build_editable(config_settings))

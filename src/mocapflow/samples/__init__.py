"""Small recordings bundled with mocapflow, for the demo, the docs and the tests.

Each file's source and licence are in ``README.md`` beside this module.

>>> from mocapflow import samples
>>> samples.path("bvh/cmu_12_01_walk.bvh").name
'cmu_12_01_walk.bvh'
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from mocapflow.errors import ParameterError

__all__ = ["path", "names"]


def names() -> list[str]:
    """Relative names of the bundled recordings (``"bvh/cmu_12_01_walk.bvh"``...)."""
    root = resources.files(__name__)
    out = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("_")):
        out += [f"{folder.name}/{f.name}" for f in sorted(folder.iterdir(), key=lambda f: f.name) if f.is_file()]
    return out


def path(name: str) -> Path:
    """The installed path of a bundled recording, e.g. ``path("bvh/cmu_12_01_walk.bvh")``.

    A bare file name is accepted when it is unique.

    Parameters
    ----------
    name : str
        The sample's name under the samples folder (:func:`names`), or its bare file name.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ParameterError
        If no sample (or more than one, for a bare name) has that name.
    """
    known = names()
    if name not in known:
        matches = [n for n in known if n.split("/")[-1] == name]
        if len(matches) != 1:
            raise ParameterError(f"no bundled sample {name!r}; samples: {known}")
        name = matches[0]
    return Path(str(resources.files(__name__).joinpath(name)))

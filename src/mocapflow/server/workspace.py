"""The workspace: the folder whose graphs and data the server shows, and the default one.

With no ``--workspace``, ``mocapflow serve`` uses :func:`default_root`
(``$MOCAPFLOW_WORKSPACE`` or ``~/.local/share/mocapflow/workspace``). A new or
empty workspace is filled by :func:`populate`: ``graphs/`` with the example
graphs and ``data/README.md`` pointing to the bundled samples. Existing files
are never overwritten.
"""

from __future__ import annotations

import os
from pathlib import Path

from mocapflow.atomic import atomic_write
from mocapflow.flow import save

__all__ = ["default_root", "populate", "prepare"]

DATA_README = """\
# Data

Put your recordings (BVH, C3D, ASF/AMC, TRC, MOT/STO, CSV) in this folder and
refer to them in graphs by workspace-relative paths, e.g. `data/trial01.c3d`.
Files and folders uploaded from the workbench (the upload buttons, or dropped on
the page) go to `uploads/` here, e.g. `data/uploads/walks/trial01.c3d`.

The recordings bundled with mocapflow need no copy: graphs name them with the
`sample:` prefix, e.g. `sample:bvh/cmu_12_01_walk.bvh` (see the example graphs in
`graphs/`). `mocapflow info` lists them.
"""


def default_root() -> Path:
    """``$MOCAPFLOW_WORKSPACE``, else ``~/.local/share/mocapflow/workspace``."""
    env = os.environ.get("MOCAPFLOW_WORKSPACE")
    return Path(env).expanduser() if env else Path.home() / ".local" / "share" / "mocapflow" / "workspace"


def populate(root: Path) -> list[Path]:
    """Write the example graphs and the data README into ``root`` where missing; the files written.

    Parameters
    ----------
    root : pathlib.Path
        The workspace folder.

    Returns
    -------
    list of pathlib.Path
        The files written (atomically), none that existed.
    """
    from mocapflow.experiments.graphs import EXAMPLES

    written = []
    for name, graph in EXAMPLES().items():
        target = root / "graphs" / name
        if not target.exists():
            save(graph, target)
            written.append(target)
    readme = root / "data" / "README.md"
    if not readme.exists():
        with atomic_write(readme) as fh:
            fh.write(DATA_README)
        written.append(readme)
    return written


def prepare(root: Path | None) -> Path:
    """The workspace folder to serve: ``root`` or the default, created, and populated if new or empty.

    Parameters
    ----------
    root : pathlib.Path, optional
        The folder; ``None``: :func:`default_root`.

    Returns
    -------
    pathlib.Path
        The folder, resolved.
    """
    root = (root if root is not None else default_root()).expanduser()
    root.mkdir(parents=True, exist_ok=True)
    if not any(root.iterdir()):
        populate(root)
    return root.resolve()

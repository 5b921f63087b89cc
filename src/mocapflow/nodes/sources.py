"""Source nodes: files, datasets, parameter sweeps and synthetic signals."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated, Callable, Iterator, Literal

import numpy as np

from mocapflow import io
from mocapflow.data.motion import Motion
from mocapflow.data.params import Params, parse_sweep
from mocapflow.data.recording import Recording
from mocapflow.data.skeleton import Skeleton
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, Range, node
from mocapflow.quaternion import from_euler


SAMPLE_PREFIX = "sample:"
"""Paths starting with this name the recordings bundled with mocapflow (``sample:bvh/cmu_12_01_walk.bvh``),
so that graphs run wherever mocapflow is installed."""


def resolve(path: str | Path) -> str:
    """``path`` with a leading ``sample:`` replaced by the folder of the bundled samples.

    Parameters
    ----------
    path : str or pathlib.Path
        A path, URL or ``sample:<path inside mocapflow/samples>``.

    Returns
    -------
    str
        The path as given, or the bundled sample's file path.
    """
    text = str(path)
    if text.startswith(SAMPLE_PREFIX):
        return str(Path(str(resources.files("mocapflow.samples"))) / text[len(SAMPLE_PREFIX):])
    return text


@node("mocapflow.io.read", category="sources", title="Read file")
def read_file(path: Annotated[Path, Doc("a motion file: BVH, C3D, ASF/AMC, TRC, MOT/STO, CSV, or a URL")]
              = Path(""),
              up_axis: Annotated[Literal["auto", "x", "y", "z"],
                                 Doc("the lab's vertical axis; auto: as the file, its format or its data say")]
              = "auto") -> Recording:
    """Read one recording (format from the extension, confirmed by content).

    ``sample:bvh/cmu_12_01_walk.bvh`` names a bundled sample. The output is a single
    value that every item of a stream shares. Set ``up_axis`` for a file written in
    another lab frame than its format's convention (nothing is rotated).
    """
    if str(path) in ("", "."):
        raise ParameterError("Read file: set 'path' to a motion file")
    return io.read(resolve(path), up_axis=None if up_axis == "auto" else up_axis)


class FileItems:
    """The items of ``paths``, each made by ``make(path)`` only when asked, in order. One that cannot be
    made raises for its item only: the next call goes on with the next path, and ``operator.length_hint``
    (the paths left) tells the run so, as it tells the item count up front. A source node of many files
    returns one (the folder and pattern nodes here, the gait plug-in's trials)."""

    def __init__(self, paths: list[str | Path], make: Callable[[str | Path], Recording]) -> None:
        self._paths, self._make, self._next = paths, make, 0

    def __iter__(self) -> "FileItems":
        return self

    def __next__(self) -> Recording:
        if self._next >= len(self._paths):
            raise StopIteration
        path = self._paths[self._next]
        self._next += 1
        return self._make(path)

    def __length_hint__(self) -> int:
        return len(self._paths) - self._next


@node("mocapflow.io.folder", category="sources", title="Dataset folder")
def dataset(pattern: Annotated[str, Doc("a folder or a glob such as data/**/*.bvh, local or a URL "
                                        "(s3://bucket/walks/, https://host/data/*.c3d)")] = "",
            lazy: Annotated[bool, Doc("read each file on the worker that first needs it (local files: their "
                                      "first bytes checked here)")] = True
            ) -> Iterator[Recording]:
    """Emit the recordings under a folder or glob, one item per file, in sorted order
    (``sample:bvh/*.bvh``: the bundled BVH files).

    Files of unknown formats are skipped. With ``lazy`` (default) each item is light: only named
    (:func:`mocapflow.io.reference`: its path, name and format), its header and samples read by the
    first node that touches them, on the worker that runs it; a local file's first bytes are checked
    here (its format confirmed by content, 0.1 ms where its header took 3), a remote file (any fsspec
    URL) is not opened here at all, the worker fetches it. A file that is not what its extension says
    fails its own item on this node (with the file's path) and the next file is read; one whose
    header or samples turn out unreadable fails the node that first reads it. Each item's rows in a
    results table say which file they came from (``source``).
    """
    from mocapflow.io.dataset import find
    from mocapflow.io.sources import is_url

    if not pattern:
        raise ParameterError("Dataset folder: set 'pattern' to a folder or a glob")
    pattern = resolve(pattern)
    try:
        files = find(pattern)
    except ParameterError as exc:
        raise ParameterError(f"Dataset folder: {exc}") from None
    if not files:
        raise ParameterError(f"Dataset folder: no motion files match {pattern!r}")
    if not lazy:
        return FileItems(files, io.read)
    return FileItems(files, lambda p: io.reference(p) if is_url(p) else io.reference(p, io.find_format(p).name))


@node("mocapflow.sweep", category="sources", title="Parameter sweep")
def sweep(values: Annotated[str, Doc("clauses name=v1,v2 or name=start:stop[:step], separated by ';'")]
          = "sigma_deg=0.5,2,5; seed=0:20") -> Iterator[Params]:
    """Emit every combination of parameter values, one item each (the first clause varies slowest).

    Nodes with a ``params`` pin take the entries whose names match their settings;
    the results table adds every entry as a column.
    """
    return iter(parse_sweep(values))  # a list's iterator: the run knows the item count up front


@node("mocapflow.synthetic.knee", category="sources", title="Synthetic knee")
def synthetic_knee(frames: Annotated[int, Range(16, 1_000_000), Doc("number of frames")] = 512,
                   rate_hz: Annotated[float, Range(1, 10_000), Doc("frame rate (Hz)")] = 100.0,
                   stride_hz: Annotated[float, Range(0.1, 10), Doc("strides per second (Hz)")] = 1.0) -> Motion:
    """A one-joint motion ("knee", Euler order ZXY) that looks like gait: flexion between about 1°
    and 63° at the stride frequency (with a second harmonic), plus small ab/adduction and rotation."""
    t = np.arange(frames) / rate_hz
    w = 2 * np.pi * stride_hz
    angles = np.stack([32.5 - 27.5 * np.cos(w * t) + 8 * np.sin(2 * w * t), 4 * np.sin(w * t + 0.5),
                       6 * np.sin(w * t - 0.3)], axis=-1)
    skeleton = Skeleton(["knee"], [-1], np.zeros((1, 3)), ["ZXY"])
    return Motion(skeleton, from_euler(angles, "ZXY", degrees=True)[None], rate_hz, name="synthetic knee")

"""A partitioned Parquet dataset of result rows: a folder per sink, one file per part, written atomically.

A run with ``output=`` (``mocapflow run ... --output results.parquet``) sends the rows of its results
sinks here instead of through the driver: each Dask task's worker writes the rows its items gave as one
part (:mod:`mocapflow.flow.parts`). The layout::

    results.parquet/
        t/                                  # the sink's node path (``/`` of a group as ``%2F``)
            part-00000000-00000039.parquet  # items 0 to 39, in item order
            part-00000040-00000081.parquet

Part names hold the first and last item they cover (eight digits, so that names sort as items do), so
a task that runs again rewrites its own part, and reading the parts in name order gives the rows in
item order. Written with pyarrow; read back with :func:`read` (or any Parquet reader:
``pyarrow.dataset.dataset("results.parquet/t")``).
"""

from __future__ import annotations

import os
from pathlib import Path
from urllib.parse import quote

from mocapflow.atomic import atomic_path
from mocapflow.data.table import Table
from mocapflow.errors import FormatError, ParameterError

__all__ = ["sink_folder", "part_name", "write_part", "parts", "read", "listing"]


def sink_folder(root: str | os.PathLike, sink: str) -> Path:
    """The folder of ``sink``'s parts (its node path) in the dataset at ``root``.

    Parameters
    ----------
    root : str or os.PathLike
        The dataset's folder (``results.parquet``).
    sink : str
        The sink's node path (URL-quoted as the folder name).

    Returns
    -------
    pathlib.Path
    """
    return Path(root) / quote(sink, safe="")


def part_name(first: int, last: int) -> str:
    """The file name of the part of items ``first`` to ``last`` (both included).

    Parameters
    ----------
    first, last : int
        The first and the last item of the part.

    Returns
    -------
    str
        ``part-<first>-<last>.parquet``, 8 digits each, so that the names sort in item order.
    """
    return f"part-{first:08d}-{last:08d}.parquet"


def write_part(table: Table, root: str | os.PathLike, sink: str, first: int, last: int) -> Path:
    """Write ``table`` (the rows of items ``first`` to ``last``) as one part of ``sink``, atomically
    (a temporary file beside it, then a rename); its path.

    Parameters
    ----------
    table : Table
        The rows the sink collected of those items.
    root : str or os.PathLike
        The dataset's folder.
    sink : str
        The sink's node path.
    first, last : int
        The first and the last item of the part.

    Returns
    -------
    pathlib.Path
        The part written.

    Raises
    ------
    ParameterError
        Without pyarrow.
    """
    try:
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - pyarrow is a dependency of the dataset output
        raise ParameterError("writing Parquet needs pyarrow: pip install pyarrow") from None
    path = sink_folder(root, sink) / part_name(first, last)
    with atomic_path(path) as tmp:
        pq.write_table(table.to_arrow(), tmp)
    return path


def parts(root: str | os.PathLike, sink: str | None = None) -> list[Path]:
    """The part files of ``sink`` (default: the dataset's only sink), in item order.

    Parameters
    ----------
    root : str or os.PathLike
        The dataset's folder.
    sink : str, optional
        The sink's node path; ``None``: the dataset's only sink.

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    ParameterError
        If ``root`` is not such a dataset, or ``sink`` is not given and it holds several sinks.
    """
    base = Path(root)
    if not base.is_dir():
        raise ParameterError(f"{str(base)!r} is not a partitioned results dataset (no such folder)")
    if sink is None:
        sinks = sorted(p for p in base.iterdir() if p.is_dir())
        if len(sinks) != 1:
            raise ParameterError(f"{str(base)!r} holds {len(sinks)} sinks' parts: name one "
                                 f"({', '.join(p.name for p in sinks)})")
        folder = sinks[0]
    else:
        folder = sink_folder(base, sink)
    return sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []


def read(root: str | os.PathLike, sink: str | None = None) -> Table:
    """The rows of ``sink``'s parts as one table, in item order (columns a part lacks are ``None``).

    Parameters
    ----------
    root : str or os.PathLike
        The dataset's folder.
    sink : str, optional
        The sink's node path; ``None``: the dataset's only sink.

    Returns
    -------
    Table

    Raises
    ------
    ParameterError
        As :func:`parts`.
    FormatError
        If a part is not a Parquet file.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = []
    for path in parts(root, sink):
        try:
            tables.append(pq.read_table(path))
        except (OSError, pa.ArrowException) as exc:
            raise FormatError(f"cannot read part: {exc}", str(path)) from None
    if not tables:
        return Table()
    return Table(pa.concat_tables(tables, promote_options="default").to_pylist())


def listing(root: str | os.PathLike, sink: str) -> Table:
    """One row per part of ``sink``: its ``file`` (path) and ``rows`` (from the Parquet footer, no rows read).

    Parameters
    ----------
    root : str or os.PathLike
        The dataset's folder.
    sink : str
        The sink's node path.

    Returns
    -------
    Table
    """
    import pyarrow.parquet as pq

    return Table({"file": str(path), "rows": pq.read_metadata(path).num_rows} for path in parts(root, sink))

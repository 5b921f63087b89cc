"""Results tables: rows of named scalar values, written as CSV, JSON lines or Parquet.

A :class:`Table` is what measuring nodes emit (one row per joint, per noise seed,
per method...) and what the results sink appends to a file. It is deliberately
small: ordered columns, rows as dicts, grouping with mean and standard deviation
for reports. Parquet goes through pyarrow when it is installed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from mocapflow.atomic import atomic_path, atomic_write
from mocapflow.data.registry import register_type
from mocapflow.errors import FormatError, ParameterError

__all__ = ["Table", "TABLE_FORMATS"]

#: The file suffixes :meth:`Table.write` writes.
TABLE_FORMATS = (".csv", ".jsonl", ".parquet")


_PLAIN = frozenset({bool, int, float, str, type(None)})
"""The cell types kept as they are (checked by exact type first: most cells are one of them)."""


def _scalar(value: Any) -> Any:
    """A JSON/CSV-friendly scalar: numpy scalars become Python ones."""
    if type(value) in _PLAIN:
        return value
    if hasattr(value, "item") and getattr(value, "shape", None) == ():
        value = value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise ParameterError(f"table cells must be scalars (number, text, bool or None), got {type(value).__name__}")


@register_type("mocapflow.Table", "Rows of named results (numbers and text), e.g. one per joint or seed")
class Table:
    """Rows with named columns, in insertion order.

    Parameters
    ----------
    rows : iterable of mapping
        Each row maps column names to scalars; missing cells are ``None``.
    """

    def __init__(self, rows: Iterable[Mapping[str, Any]] = ()) -> None:
        self.rows: list[dict[str, Any]] = []
        self.columns: list[str] = []
        self.extend(rows)

    def extend(self, rows: Iterable[Mapping[str, Any]]) -> "Table":
        """Append rows (mappings of column to scalar); new columns are added in order met. Returns ``self``.

        Parameters
        ----------
        rows : iterable of mapping of str to scalar
            The rows.

        Returns
        -------
        Table
            ``self``.

        Raises
        ------
        ParameterError
            A row that is not a mapping or a cell that is not a scalar (number, text, bool or ``None``).
        """
        known = set(self.columns)
        for row in rows:
            if not isinstance(row, Mapping):
                raise ParameterError(f"a table row must be a mapping of column -> value, got {type(row).__name__}")
            clean = {str(k): _scalar(v) for k, v in row.items()}
            if not known.issuperset(clean):
                for k in clean:
                    if k not in known:
                        known.add(k)
                        self.columns.append(k)
            self.rows.append(clean)
        return self

    def extend_table(self, table: "Table", **values: Any) -> "Table":
        """Append another table's rows, with constant columns ``values`` in front (a row's own cell wins),
        as ``self.extend(table.with_columns(**values))`` does but without checking its cells again (a
        table's cells are clean). Returns ``self``.

        Parameters
        ----------
        table : Table
            The rows to append (copied).
        **values : scalar
            Constant columns put in front of each row, e.g. a sweep's parameters.

        Returns
        -------
        Table
            ``self``.

        Raises
        ------
        ParameterError
            A value of ``values`` that is not a scalar.

        Examples
        --------
        >>> t = Table([{"a": 1}]).extend_table(Table([{"b": 2}]), source="walk.c3d")
        >>> t.rows, t.columns
        ([{'a': 1}, {'source': 'walk.c3d', 'b': 2}], ['a', 'source', 'b'])
        """
        front = {str(k): _scalar(v) for k, v in values.items()}
        if not table.rows:
            return self
        known = set(self.columns)
        for k in [*front, *table.columns]:
            if k not in known:
                known.add(k)
                self.columns.append(k)
        self.rows.extend([{**front, **row} for row in table.rows] if front else [dict(row) for row in table.rows])
        return self

    def with_columns(self, **values: Any) -> "Table":
        """A copy with constant columns added in front (e.g. the sweep's parameters)."""
        return Table({**{k: _scalar(v) for k, v in values.items()}, **row} for row in self.rows)

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self):
        return iter(self.rows)

    def __repr__(self) -> str:
        return f"Table({len(self)} rows, columns={self.columns})"

    def _repr_html_(self) -> str:
        """The notebook display: a summary and the rows (:func:`mocapflow.display.html`)."""
        from mocapflow.display import html

        return html(self)

    # ------------------------------------------------------------------ interop
    def to_pandas(self):
        """The rows as a :class:`pandas.DataFrame`, columns in order (missing cells ``None``/NaN).

        Needs pandas (``pip install "mocapflow[interop]"``).
        """
        from mocapflow.display.optional import require

        pd = require("pandas", "Table.to_pandas")
        return pd.DataFrame.from_records(self.rows, columns=self.columns)

    def to_arrow(self):
        """The rows as a :class:`pyarrow.Table` (one column per name, types inferred by pyarrow)."""
        from mocapflow.display.optional import require

        pa = require("pyarrow", "Table.to_arrow")
        return pa.table({c: [r.get(c) for r in self.rows] for c in self.columns})

    @classmethod
    def from_pandas(cls, frame) -> "Table":
        """A table from a :class:`pandas.DataFrame` (its index is dropped; NaN cells become ``None``).

        Parameters
        ----------
        frame : pandas.DataFrame
            The frame; its columns become the table's.

        Returns
        -------
        Table

        Raises
        ------
        ParameterError
            If ``frame`` is not a DataFrame, its column names are not unique or a cell is not a scalar.
        """
        from mocapflow.display.optional import require

        pd = require("pandas", "Table.from_pandas")
        if not isinstance(frame, pd.DataFrame):
            raise ParameterError(f"Table.from_pandas needs a pandas DataFrame, got {type(frame).__name__}")
        columns = [str(c) for c in frame.columns]
        if len(set(columns)) != len(columns):
            raise ParameterError(f"Table.from_pandas: column names must be unique, got {columns}")
        cells = frame.astype(object).where(frame.notna(), None).itertuples(index=False, name=None)
        return cls(dict(zip(columns, row)) for row in cells)

    def column(self, name: str) -> list[Any]:
        """The values of column ``name``, one per row (``None`` where a row lacks it).

        Parameters
        ----------
        name : str
            The column.

        Returns
        -------
        list

        Raises
        ------
        ParameterError
            No such column (the columns are named).
        """
        if name not in self.columns:
            raise ParameterError(f"no column {name!r}; columns are {self.columns}")
        return [row.get(name) for row in self.rows]

    def where(self, **equal: Any) -> "Table":
        """The rows whose columns equal the given values."""
        return Table(r for r in self.rows if all(r.get(k) == v for k, v in equal.items()))

    def group_stats(self, by: Sequence[str], values: Sequence[str]) -> "Table":
        """One row per distinct ``by`` combination (first-seen order) with
        ``<v>_mean``, ``<v>_sd`` (sample sd, ``n - 1``) and ``n`` for each value column.

        Parameters
        ----------
        by : sequence of str
            The columns whose distinct combinations make the groups.
        values : sequence of str
            The numeric columns summarised.

        Returns
        -------
        Table
        """
        groups: dict[tuple, list[dict]] = {}
        for row in self.rows:
            groups.setdefault(tuple(row.get(k) for k in by), []).append(row)
        out = []
        for key, rows in groups.items():
            res = dict(zip(by, key))
            for v in values:
                xs = [float(r[v]) for r in rows if r.get(v) is not None]
                mean = sum(xs) / len(xs) if xs else math.nan
                sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
                res[f"{v}_mean"], res[f"{v}_sd"] = mean, sd
            res["n"] = len(rows)
            out.append(res)
        return Table(out)

    # ------------------------------------------------------------------ files
    def to_csv_text(self) -> str:
        """The table as CSV text: a header of the columns, empty cells for ``None``."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self.columns)
        columns = self.columns
        writer.writerows([row.get(k) for k in columns] for row in self.rows)   # csv writes None as ""
        return buf.getvalue()

    def write(self, path: str | os.PathLike) -> Path:
        """Write to ``.csv``, ``.jsonl`` or ``.parquet`` (by suffix), atomically.

        Parameters
        ----------
        path : str or os.PathLike
            The file; its suffix picks the format.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix not in TABLE_FORMATS:
            raise ParameterError(f"results file must end in one of {TABLE_FORMATS}, got {p.name!r}")
        if suffix == ".csv":
            with atomic_write(p, "w", newline="") as fh:
                fh.write(self.to_csv_text())
        elif suffix == ".jsonl":
            with atomic_write(p, "w") as fh:
                for row in self.rows:
                    fh.write(json.dumps(row, allow_nan=True) + "\n")
        else:
            try:
                import pyarrow as pa
                import pyarrow.parquet as pq
            except ImportError:  # pragma: no cover - pyarrow is in the test extras
                raise ParameterError("writing Parquet needs pyarrow: pip install pyarrow") from None
            data = {c: [r.get(c) for r in self.rows] for c in self.columns}
            with atomic_path(p) as tmp:
                pq.write_table(pa.table(data), tmp)
        return p

    @classmethod
    def read(cls, path: str | os.PathLike) -> "Table":
        """Read a table written by :meth:`write` (CSV numbers come back as floats or ints).

        Parameters
        ----------
        path : str or os.PathLike
            A ``.csv``, ``.jsonl`` or ``.parquet`` file.

        Returns
        -------
        Table
        """
        p = Path(path)
        suffix = p.suffix.lower()
        try:
            if suffix == ".csv":
                with open(p, newline="", encoding="utf-8") as fh:
                    return cls({k: _parse_cell(v) for k, v in row.items()} for row in csv.DictReader(fh))
            if suffix == ".jsonl":
                with open(p, encoding="utf-8") as fh:
                    return cls(json.loads(line) for line in fh if line.strip())
            if suffix == ".parquet":
                import pyarrow.parquet as pq
                return cls(pq.read_table(p).to_pylist())
        except (OSError, ValueError, csv.Error) as exc:
            raise FormatError(f"cannot read table: {exc}", str(p)) from None
        raise ParameterError(f"results file must end in one of {TABLE_FORMATS}, got {p.name!r}")


def _parse_cell(text: str) -> Any:
    if text == "":
        return None
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return {"True": True, "False": False}.get(text, text)

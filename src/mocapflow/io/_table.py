"""Shared helpers for delimited text tables (TRC, MOT/STO, CSV).

Values every table reader treats alike (:func:`parse_numbered_rows`):

- a blank field or ``nan`` is a gap (NaN), as every tool writes one;
- an infinite value (``inf`` or a number that overflows float64, ``1e400``) is a
  :class:`FormatError` naming its line and column: no recording holds an infinite
  coordinate or angle, and keeping it would poison every mean, filter and plot;
- the last row cut short by the end of the file (no line break after it: the file
  was cut mid-row) is dropped with a :class:`FormatWarning` naming the file and the
  line: the rows before it are whole, and its last value may be cut mid-number.
  A short row elsewhere is what each reader says (TRC and Vicon CSV: ragged, NaN;
  MOT/STO and plain CSV: an error). A file cut exactly at a line end reads as the rows present (the
  readers compare them with the declared count).
"""

from __future__ import annotations

import warnings

import numpy as np

from mocapflow.data.channel import ScalarChannel
from mocapflow.errors import FormatError
from mocapflow.io._common import FormatWarning


def read_lines(path) -> list[str]:
    """The file's lines (any line ending), decoded as UTF-8 or Latin-1."""
    return read_text_lines(path)[0]


def read_text_lines(path) -> tuple[list[str], bool]:
    """The file's lines and whether the file ends inside its last line (no line break after it)."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", str(path)) from None
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return text.splitlines(), bool(text) and text[-1] not in "\r\n"


def guess_delimiter(line: str) -> str | None:
    """Tab, comma or ``None`` (any whitespace)."""
    if "\t" in line:
        return "\t"
    if "," in line:
        return ","
    return None


def split(line: str, delim: str | None) -> list[str]:
    return line.split() if delim is None else line.split(delim)


def is_blank(line: str, delim: str | None) -> bool:
    return not line.strip() or (delim is not None and not line.replace(delim, "").strip())


def parse_rows(lines: list[str], first_line: int, ncols: int, delim: str | None, path: str,
               pad: bool = True, *, columns: list[str] | None = None, cut: bool = False) -> np.ndarray:
    """Parse data lines into an (R, ncols) float array; blank fields are NaN.

    ``first_line`` is the 1-based number of ``lines[0]``. Rows with fewer fields
    are padded with NaN when ``pad`` (ragged TRC); extra fields must be blank.
    Blank lines are skipped. ``columns`` names the columns in errors; ``cut``
    says that the file ends inside ``lines[-1]`` (see the module docstring).
    """
    return parse_numbered_rows(lines, first_line, ncols, delim, path, pad, columns=columns, cut=cut)[0]


def drop_cut_last_row(lines: list[str], first_line: int, ncols: int, delim: str | None, path: str) -> list[str]:
    """``lines`` without its last row when that row is short (the file ends inside it), with a warning."""
    k = len(lines) - 1
    while k >= 0 and is_blank(lines[k], delim):
        k -= 1
    if k < 0 or k != len(lines) - 1 or len(split(lines[k], delim)) >= ncols:
        return lines
    warnings.warn(FormatWarning(f"{path}: line {first_line + k}: the file ends inside this row "
                                f"({len(split(lines[k], delim))} of {ncols} fields; cut short?); the row is "
                                f"dropped, the rows before it are read"), stacklevel=4)
    return lines[:k]


def parse_numbered_rows(lines: list[str], first_line: int, ncols: int, delim: str | None, path: str,
                        pad: bool = True, *, columns: list[str] | None = None,
                        cut: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """:func:`parse_rows` and the 1-based line number of each row, shape (R,)."""
    if cut:
        lines = drop_cut_last_row(lines, first_line, ncols, delim, path)
    rows = []
    numbers = []
    for k, line in enumerate(lines):
        if is_blank(line, delim):
            continue
        f = split(line, delim)
        if len(f) < ncols:
            if not pad:
                raise FormatError(f"expected {ncols} values, found {len(f)} (truncated?)", path,
                                  line=first_line + k)
            f = f + [""] * (ncols - len(f))
        elif len(f) > ncols:
            if any(x.strip() for x in f[ncols:]):
                raise FormatError(f"expected {ncols} values, found {len([x for x in f if x.strip()])}",
                                  path, line=first_line + k)
            f = f[:ncols]
        rows.append(f)
        numbers.append(first_line + k)
    if not rows:
        return np.zeros((0, ncols)), np.zeros(0, dtype=np.int64)
    flat = [x if x.strip() else "nan" for r in rows for x in r]
    try:
        values = np.array(flat, dtype=np.float64).reshape(len(rows), ncols)
    except ValueError:
        for r, ln in zip(rows, numbers):
            for x in r:
                try:
                    float(x if x.strip() else "nan")
                except ValueError:
                    raise FormatError(f"not a number: {x.strip()[:30]!r}", path, line=ln) from None
        raise  # pragma: no cover
    inf = np.isinf(values)
    if inf.any():
        r, c = np.argwhere(inf)[0]
        name = f" ({columns[c]!r})" if columns is not None and c < len(columns) else ""
        raise FormatError(f"column {c + 1}{name} holds {rows[r][c].strip()[:30]!r}, which is infinite in float64 "
                          f"(a gap is a blank field or nan)", path, line=int(numbers[r]))
    return values, np.array(numbers)


def time_axis(t: np.ndarray) -> dict:
    """Uniform ``rate``/``start`` when the times are evenly spaced to 10 % of a step
    (files round their time column), else explicit ``times``."""
    n = t.size
    if n >= 2 and np.all(np.diff(t) > 0):
        dt = (t[-1] - t[0]) / (n - 1)
        grid = t[0] + dt * np.arange(n)
        if np.max(np.abs(t - grid)) <= 0.1 * dt and np.isfinite(1.0 / dt):
            rate = 1.0 / dt
            if abs(rate - round(rate)) < 1e-6 * rate:
                rate = float(round(rate))
            return {"rate": rate, "start": float(t[0])}
    if n == 1:
        return {"rate": 1.0, "start": float(t[0])}
    return {"times": t}


def channels_from_columns(labels, values, time_kw, units=None) -> dict:
    units = units or [""] * len(labels)
    return {lab: ScalarChannel(values[:, i], name=lab, unit=units[i], **time_kw)
            for i, lab in enumerate(labels)}


def unique(labels: list[str]) -> list[str]:
    """Labels made unique by ``#2``, ``#3`` suffixes (for dict keys)."""
    seen: dict[str, int] = {}
    out = []
    for lab in labels:
        if lab in seen:
            seen[lab] += 1
            out.append(f"{lab}#{seen[lab]}")
        else:
            seen[lab] = 1
            out.append(lab)
    return out

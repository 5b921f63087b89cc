"""The argument checks the data classes share: a bad value becomes a one-line :class:`ParameterError`.

A notebook user who passes ``rate=None``, an array of strings or ``degrees="yes"`` gets an error that names
the argument and what it must be, not numpy's ``could not convert string to float``.

Examples
--------
>>> rate_hz(120)
120.0
>>> rate_hz(None)
Traceback (most recent call last):
...
mocapflow.errors.ParameterError: rate must be a positive number of Hz; got None
>>> float_array([["1.5", "x"]], name="positions")
Traceback (most recent call last):
...
mocapflow.errors.ParameterError: positions must be numbers; got an array of <U3 (text)
>>> flag("yes", name="degrees")
Traceback (most recent call last):
...
mocapflow.errors.ParameterError: degrees must be True or False; got 'yes'
>>> unique_names(["LHEE", "RHEE", "LHEE"], what="marker labels")
Traceback (most recent call last):
...
mocapflow.errors.ParameterError: marker labels must be unique; repeated: ['LHEE']
"""

from __future__ import annotations

from numbers import Real

import numpy as np

from mocapflow.errors import ParameterError

__all__ = ["rate_hz", "float_array", "flag", "unique_names"]


def rate_hz(value, *, name: str = "rate") -> float:
    """``value`` as a sampling rate in Hz: a finite real number above 0 (not a bool or a string).

    Parameters
    ----------
    value : object
        What was given.
    name : str, keyword-only
        The argument's name in the message.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        If ``value`` is not such a rate (the message names ``name``).
    """
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (Real, np.integer, np.floating)):
        raise ParameterError(f"{name} must be a positive number of Hz; got {value!r}")
    rate = float(value)
    if not np.isfinite(rate) or rate <= 0:
        raise ParameterError(f"{name} must be a positive number of Hz; got {value!r}")
    return rate


def float_array(values, *, name: str) -> np.ndarray:
    """``values`` as a float64 array; text, objects or ragged lists are refused by name.

    Parameters
    ----------
    values : array_like
        What was given.
    name : str, keyword-only
        The argument's name in the message.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    ParameterError
        If ``values`` are not numbers (the message names ``name``).
    """
    try:
        arr = np.asarray(values)
    except ValueError as exc:  # ragged nested lists
        raise ParameterError(f"{name} must be a regular array of numbers; {exc}") from None
    if arr.dtype.kind in "USO" and arr.size:
        kind = {"U": "text", "S": "bytes", "O": "objects"}[arr.dtype.kind]
        if arr.dtype.kind != "O" or not all(isinstance(v, (Real, np.number)) for v in arr.flat):
            raise ParameterError(f"{name} must be numbers; got an array of {arr.dtype} ({kind})")
    if arr.dtype.kind == "c":
        raise ParameterError(f"{name} must be real numbers; got complex values")
    return np.asarray(arr, dtype=np.float64)


def flag(value, *, name: str) -> bool:
    """``value`` as a bool; only ``True`` / ``False`` (and numpy's) are accepted, never ``"yes"`` or ``1``.

    Parameters
    ----------
    value : object
        What was given.
    name : str, keyword-only
        The argument's name in the message.

    Returns
    -------
    bool

    Raises
    ------
    ParameterError
        If ``value`` is not a bool (the message names ``name``).
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ParameterError(f"{name} must be True or False; got {value!r}")


def unique_names(names, *, what: str) -> list[str]:
    """``names`` as strings, each once; repeats are named in the error.

    Parameters
    ----------
    names : iterable
        What was given (each taken as ``str(name)``).
    what : str, keyword-only
        What the names name (``"marker labels"``), in the message.

    Returns
    -------
    list of str

    Raises
    ------
    ParameterError
        If a name is repeated.
    """
    names = [str(n) for n in names]
    if len(set(names)) != len(names):
        seen: set[str] = set()
        dup = sorted({n for n in names if n in seen or seen.add(n)})
        raise ParameterError(f"{what} must be unique; repeated: {dup}")
    return names

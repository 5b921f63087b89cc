"""Parameter sets: the items of a sweep, which override node settings by name.

A sweep source emits one :class:`Params` per combination of values; a node that
takes an optional ``params`` pin reads the entries it knows (``sigma_deg``,
``seed``, ``threshold_deg``...) in place of its own settings, and the results
sink writes all entries as columns beside each row.
"""

from __future__ import annotations

import itertools
from typing import Any, Mapping

from mocapflow.data.registry import register_type
from mocapflow.errors import ParameterError

__all__ = ["Params", "parse_sweep", "merged"]


@register_type("mocapflow.Params", "A set of named parameter values, one item of a sweep")
class Params(dict):
    """A ``dict`` of parameter name → scalar value."""


def _values(name: str, text: str) -> list[Any]:
    text = text.strip()
    if ":" in text and "," not in text:
        parts = text.split(":")
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            raise ParameterError(f"sweep {name}: range {text!r} must be start:stop[:step] numbers") from None
        if len(nums) not in (2, 3) or (len(nums) == 3 and nums[2] == 0):
            raise ParameterError(f"sweep {name}: range {text!r} must be start:stop[:step] with step ≠ 0")
        start, stop = nums[0], nums[1]
        step = nums[2] if len(nums) == 3 else 1.0
        count = int((stop - start) / step + 1e-9)
        if count <= 0:
            raise ParameterError(f"sweep {name}: range {text!r} is empty (stop is exclusive)")
        out = [start + i * step for i in range(count)]
        return [int(v) for v in out] if all(float(p).is_integer() for p in nums) else out
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise ParameterError(f"sweep {name}: no values given")
    return [_number(t) for t in items]


def _number(text: str) -> Any:
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_sweep(spec: str) -> list[Params]:
    """Parse ``"sigma_deg=0.5,2,5; seed=0:20"`` into the product of the value lists.

    Each clause is ``name=v1,v2,...`` (numbers or words) or ``name=start:stop[:step]``
    (stop exclusive, as Python's ``range``). Clauses are separated by ``;``; the
    first clause varies slowest.

    Parameters
    ----------
    spec : str
        The clauses.

    Returns
    -------
    list of Params
        One per combination.

    Raises
    ------
    ParameterError
        If a clause cannot be read.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ParameterError("a sweep needs at least one clause such as 'sigma_deg=0.5,2,5'")
    names, lists = [], []
    for clause in spec.split(";"):
        if not clause.strip():
            continue
        name, eq, values = clause.partition("=")
        name = name.strip()
        if not eq or not name.isidentifier():
            raise ParameterError(f"sweep clause {clause.strip()!r} must look like name=values")
        if name in names:
            raise ParameterError(f"sweep parameter {name!r} is given twice")
        names.append(name)
        lists.append(_values(name, values))
    return [Params(zip(names, combo)) for combo in itertools.product(*lists)]


def merged(params: Mapping[str, Any] | None, **settings: Any) -> dict[str, Any]:
    """``settings`` overridden by ``params`` where names match (``params`` may be ``None``).

    Parameters
    ----------
    params : mapping of str to object, optional
        The values that win (a sweep's entry).
    **settings
        The node's own settings.

    Returns
    -------
    dict
    """
    return settings if params is None else {k: params.get(k, v) for k, v in settings.items()}

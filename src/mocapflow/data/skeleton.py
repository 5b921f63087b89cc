"""Skeletons: a tree (or forest) of joints with offsets and rotation orders."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mocapflow.data.registry import register_type
from mocapflow.errors import ParameterError

__all__ = ["Skeleton", "EndSite"]

_ORDERS = {a + b + c for a in "XYZ" for b in "XYZ" for c in "XYZ" if len({a, b, c}) == 3}


@dataclass(frozen=True)
class EndSite:
    """A leaf point (BVH ``End Site``): its ``parent`` joint index, ``offset`` (3,) and optional ``name``."""

    parent: int
    offset: tuple[float, float, float]
    name: str = ""


@register_type("mocapflow.Skeleton", "Joint names, parent indices, offsets and per-joint rotation orders")
@dataclass(eq=False)
class Skeleton:
    """A hierarchy of joints.

    Parameters
    ----------
    names : list of str, length J
        Joint names (unique; may contain spaces or colons).
    parents : array_like of int, shape (J,)
        Parent index of each joint, ``-1`` for a root; parents precede children.
    offsets : array_like, shape (J, 3)
        Joint position in its parent's frame at rest (length unit of the file).
    orders : list of str, length J
        Intrinsic Euler order of each joint's rotation (scipy names, e.g. ``"ZXY"``).
    channels : list of tuple of str, optional
        The file's channel names per joint (BVH ``Xposition``..., ``Zrotation``),
        kept so that a writer can reproduce the layout.
    end_sites : list of EndSite, optional
    unit : str, optional
        Length unit of the offsets.
    """

    names: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    orders: list[str] = field(default_factory=list)
    channels: list[tuple[str, ...]] = field(default_factory=list)
    end_sites: list[EndSite] = field(default_factory=list)
    unit: str = ""

    def __post_init__(self) -> None:
        self.names = [str(n) for n in self.names]
        j = len(self.names)
        self.parents = np.asarray(self.parents, dtype=np.intp).reshape(-1)
        self.offsets = np.asarray(self.offsets, dtype=np.float64)
        if self.parents.shape != (j,):
            raise ParameterError(f"parents must have shape ({j},); got {self.parents.shape}")
        if self.offsets.shape != (j, 3):
            raise ParameterError(f"offsets must have shape ({j}, 3); got {self.offsets.shape}")
        if len(set(self.names)) != j:
            dup = sorted({n for n in self.names if self.names.count(n) > 1})
            raise ParameterError(f"joint names must be unique; repeated: {dup}")
        for i, p in enumerate(self.parents):
            if not (p == -1 or 0 <= p < i):
                allowed = "-1: the first joint is a root" if i == 0 else f"-1 or an earlier joint (0..{i - 1})"
                raise ParameterError(f"joint {self.names[i]!r}: parent index {p} must be {allowed}; "
                                     f"parents precede their children")
        if not self.orders:
            self.orders = ["ZXY"] * j
        self.orders = [str(o) for o in self.orders]
        if len(self.orders) != j:
            raise ParameterError(f"orders must name one rotation order per joint ({j}); got {len(self.orders)}")
        for name, o in zip(self.names, self.orders):
            if o not in _ORDERS:
                raise ParameterError(f"joint {name!r}: rotation order must be an intrinsic Tait-Bryan "
                                     f"sequence such as 'ZXY'; got {o!r}")
        self.channels = [tuple(c) for c in self.channels]
        if self.channels and len(self.channels) != j:
            raise ParameterError(f"channels must list one tuple per joint ({j}); got {len(self.channels)}")
        self._index = {n: i for i, n in enumerate(self.names)}

    def __len__(self) -> int:
        return len(self.names)

    def __repr__(self) -> str:
        return f"Skeleton({len(self)} joints, roots={[self.names[i] for i in self.roots]}, unit={self.unit!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Skeleton):
            return NotImplemented
        return (self.names == other.names and np.array_equal(self.parents, other.parents)
                and np.allclose(self.offsets, other.offsets) and self.orders == other.orders)

    __hash__ = None  # type: ignore[assignment]

    def __getstate__(self):
        d = dict(self.__dict__)
        d.pop("_index", None)
        return d

    def __setstate__(self, d):
        self.__dict__.update(d)
        self._index = {n: i for i, n in enumerate(self.names)}

    @property
    def roots(self) -> list[int]:
        """Indices of root joints (parent ``-1``)."""
        return np.flatnonzero(self.parents == -1).tolist()

    def index(self, joint: str | int) -> int:
        """The index of a joint given by name or index.

        Parameters
        ----------
        joint : str or int
            A joint's name, or its index.

        Returns
        -------
        int

        Raises
        ------
        ParameterError
            If there is no such joint.
        """
        if isinstance(joint, (int, np.integer)):
            if not 0 <= int(joint) < len(self):
                raise ParameterError(f"joint index {joint} out of range 0..{len(self) - 1}")
            return int(joint)
        try:
            return self._index[joint]
        except KeyError:
            raise ParameterError(f"unknown joint {joint!r}; joints: {self.names}") from None

    def children(self, joint: str | int) -> list[int]:
        """The indices of the joints whose parent is ``joint`` (a name or an index), in order.

        Parameters
        ----------
        joint : str or int
            A joint's name, or its index.

        Returns
        -------
        list of int
        """
        i = self.index(joint)
        return np.flatnonzero(self.parents == i).tolist()

    def parent(self, joint: str | int) -> int:
        """The index of the parent of ``joint`` (a name or an index), ``-1`` for a root.

        Parameters
        ----------
        joint : str or int
            A joint's name, or its index.

        Returns
        -------
        int
        """
        return int(self.parents[self.index(joint)])

    def chain(self, joint: str | int) -> list[int]:
        """Indices from a root down to ``joint``.

        Parameters
        ----------
        joint : str or int
            A joint's name, or its index.

        Returns
        -------
        list of int
            The root's index first, ``joint``'s last.
        """
        i = self.index(joint)
        out = []
        while i != -1:
            out.append(i)
            i = int(self.parents[i])
        return out[::-1]

    def rest_positions(self) -> np.ndarray:
        """Joint positions (J, 3) at rest (all rotations identity, no root translation)."""
        pos = np.zeros((len(self), 3))
        for i, p in enumerate(self.parents):
            pos[i] = self.offsets[i] + (pos[p] if p >= 0 else 0.0)
        return pos

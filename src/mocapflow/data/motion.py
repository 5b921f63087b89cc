"""Motion: a skeleton animated by per-joint rotations and joint translations.

Storage is one ``(J, N, 4)`` float64 array of local joint rotations (unit
quaternions ``[w, x, y, z]``, time on axis -2), so that 31 joints x 10 000 frames
is one 10 MB block; :meth:`Motion.channel` gives a :class:`QuaternionChannel`
view of one joint without copying.

Translations: ``translations`` maps a joint index to an ``(N, 3)`` array of its
local position, which replaces the joint's rest offset (BVH position channels;
the root's is the root translation).

Forward kinematics (:meth:`Motion.world_positions`)::

    R_j = R_parent(j) * q_j                      (world rotation)
    p_j = p_parent(j) + rotate(R_parent(j), t_j)  (t_j = translation or offset)
"""

from __future__ import annotations

import numpy as np

from mocapflow.data.axes import check_up_axis, reorientation, reorientation_quaternion
from mocapflow.data.checks import flag, float_array, rate_hz
from mocapflow.data.channel import QuaternionChannel, VectorChannel, _q, _rotate
from mocapflow.data.frames import Frames
from mocapflow.data.registry import register_type
from mocapflow.data.skeleton import Skeleton
from mocapflow.errors import ParameterError

__all__ = ["Motion"]


@register_type("mocapflow.Motion", "A skeleton animated by per-joint rotations and a root translation")
class Motion(Frames):
    """A skeleton plus local joint rotations over time.

    Parameters
    ----------
    skeleton : Skeleton
    rotations : array_like, shape (J, N, 4)
        Local rotation of each joint relative to its parent, scalar first.
    rate : float
        Frames per second (Hz).
    start : float, default 0
        Time of the first frame (s).
    translations : dict of int -> array (N, 3), optional
        Local positions replacing the rest offsets (the root translation at least,
        for a moving root).
    name : str, optional
    up_axis : {"x", "y", "z"}, optional
        The vertical axis of the world frame (:mod:`mocapflow.data.axes`); ``None`` when unknown.
    """

    def __init__(self, skeleton: Skeleton, rotations, rate: float, start: float = 0.0,
                 translations: dict | None = None, name: str = "", up_axis: str | None = None) -> None:
        if not isinstance(skeleton, Skeleton):
            raise ParameterError(f"skeleton must be a Skeleton; got {type(skeleton).__name__}")
        rotations = float_array(rotations, name="rotations")
        j = len(skeleton)
        if rotations.ndim != 3 or rotations.shape[0] != j or rotations.shape[2] != 4:
            raise ParameterError(f"rotations must have shape ({j}, N, 4); got {rotations.shape}")
        rate = rate_hz(rate)
        n = rotations.shape[1]
        self.skeleton = skeleton
        self.rotations = rotations
        self.rate = rate
        self.start = float(start)
        self.name = name
        self.up_axis = None if up_axis is None else check_up_axis(up_axis)
        self.translations: dict[int, np.ndarray] = {}
        for k, v in (translations or {}).items():
            idx = skeleton.index(k)
            v = np.asarray(v, dtype=np.float64)
            if v.shape != (n, 3):
                raise ParameterError(f"translation of joint {skeleton.names[idx]!r} must have shape "
                                     f"({n}, 3); got {v.shape}")
            self.translations[idx] = v

    # ------------------------------------------------------------------ basics
    @property
    def n_frames(self) -> int:
        """The number of frames ``N``."""
        return int(self.rotations.shape[1])

    @property
    def n_joints(self) -> int:
        """The number of joints ``J``."""
        return len(self.skeleton)

    def __repr__(self) -> str:
        return (f"Motion({self.n_joints} joints, {self.n_frames} frames @ {self.rate:g} Hz, "
                f"start={self.start:g} s, up={self.up_axis or '?'})")

    def _repr_html_(self) -> str:
        """The notebook display: a summary and a small time plot (:func:`mocapflow.display.html`)."""
        from mocapflow.display import html

        return html(self)

    def show(self, *, max_points: int = 1000, height: int = 360):
        """An interactive notebook view: the 3D player and a time plot on one time cursor (:func:`mocapflow.show`).

        Parameters
        ----------
        max_points : int, keyword-only
            At most this many frames are sent (evenly spaced, first and last kept).
        height : int, keyword-only
            Height of the view in pixels (120 to 2000).

        Returns
        -------
        MocapflowWidget
        """
        from mocapflow.display.widget import show

        return show(self, max_points=max_points, height=height)

    def channel(self, joint: str | int) -> QuaternionChannel:
        """The local rotation of ``joint`` as a :class:`QuaternionChannel` (a view, no copy).

        Parameters
        ----------
        joint : str or int
            Joint name or index.

        Returns
        -------
        QuaternionChannel
        """
        i = self.skeleton.index(joint)
        return QuaternionChannel(self.rotations[i], rate=self.rate, start=self.start,
                                 name=self.skeleton.names[i], unit="quaternion")

    def channels(self) -> dict[str, QuaternionChannel]:
        """Every joint's local rotation as a :class:`QuaternionChannel`, by joint name (views, no copy)."""
        return {n: self.channel(i) for i, n in enumerate(self.skeleton.names)}

    def translation(self, joint: str | int) -> VectorChannel:
        """Local translation of ``joint`` (its offset repeated if it has no translation channels).

        Parameters
        ----------
        joint : str or int
            Joint name or index.

        Returns
        -------
        VectorChannel
            ``(N, 3)``, in the skeleton's length unit.
        """
        i = self.skeleton.index(joint)
        v = self.translations.get(i)
        if v is None:
            v = np.broadcast_to(self.skeleton.offsets[i], (self.n_frames, 3)).copy()
        return VectorChannel(v, rate=self.rate, start=self.start, name=self.skeleton.names[i],
                             unit=self.skeleton.unit)

    @property
    def root_translation(self) -> VectorChannel:
        """Translation of the first root joint, shape (N, 3)."""
        return self.translation(self.skeleton.roots[0])

    # ------------------------------------------------------------------ Euler
    def euler(self, joint: str | int, degrees: bool = False, unwrap: bool = True) -> np.ndarray:
        """Euler angles (N, 3) of ``joint`` in its own intrinsic order (``skeleton.orders``).

        Angles are in that order's axis sequence (for ``"ZXY"``: z, x, y). With
        ``unwrap`` the first and third angles are unwrapped over time (no 2 pi jumps).

        Parameters
        ----------
        joint : str or int
            Joint name or index.
        degrees : bool
            Whether to return degrees (else radians).
        unwrap : bool
            Whether to unwrap the first and third angles over time.

        Returns
        -------
        numpy.ndarray, shape (N, 3)
        """
        i = self.skeleton.index(joint)
        degrees, unwrap = flag(degrees, name="degrees"), flag(unwrap, name="unwrap")
        seq = self.skeleton.orders[i]
        q = self.rotations[i]
        out = np.full((self.n_frames, 3), np.nan)
        good = ~np.isnan(q).any(axis=-1)
        if good.any():
            ang = np.asarray(_q().to_euler(q[good], seq, degrees=False), dtype=np.float64)
            if unwrap and ang.shape[0] > 1:
                ang[:, 0] = np.unwrap(ang[:, 0])
                ang[:, 2] = np.unwrap(ang[:, 2])
            out[good] = ang
        return np.degrees(out) if degrees else out

    def set_euler(self, joint: str | int, angles, degrees: bool = False) -> None:
        """Set ``joint``'s rotations from Euler angles (N, 3) in its own order.

        Parameters
        ----------
        joint : str or int
            Joint name or index.
        angles : array_like, shape (N, 3)
            Angles in the joint's order (``skeleton.orders``).
        degrees : bool
            Whether ``angles`` are in degrees (else radians).

        Raises
        ------
        ParameterError
            If ``angles`` is not ``(N, 3)``.
        """
        i = self.skeleton.index(joint)
        angles = float_array(angles, name="angles")
        degrees = flag(degrees, name="degrees")
        if angles.shape != (self.n_frames, 3):
            raise ParameterError(f"angles must have shape ({self.n_frames}, 3); got {angles.shape}")
        q = np.full((self.n_frames, 4), np.nan)
        good = ~np.isnan(angles).any(axis=-1)
        if good.any():
            q[good] = _q().from_euler(angles[good], self.skeleton.orders[i], degrees=degrees)
        self.rotations[i] = q

    @classmethod
    def from_euler(cls, skeleton: Skeleton, angles, rate: float, degrees: bool = False,
                   **kwargs) -> "Motion":
        """Build from Euler angles (J, N, 3), each joint in its own order.

        Parameters
        ----------
        skeleton : Skeleton
            The joints, with their orders.
        angles : array_like, shape (J, N, 3)
            Per joint and frame, angles in the joint's order.
        rate : float
            Frames per second.
        degrees : bool
            Whether ``angles`` are in degrees (else radians).
        **kwargs
            Further arguments of :class:`Motion` (``translations``, ``start``, ``name``, ...).

        Returns
        -------
        Motion

        Raises
        ------
        ParameterError
            If ``angles`` is not ``(J, N, 3)``.
        """
        angles = float_array(angles, name="angles")
        degrees = flag(degrees, name="degrees")
        j = len(skeleton)
        if angles.ndim != 3 or angles.shape[0] != j or angles.shape[2] != 3:
            raise ParameterError(f"angles must have shape ({j}, N, 3); got {angles.shape}")
        rot = np.empty(angles.shape[:2] + (4,))
        Q = _q()
        for i, seq in enumerate(skeleton.orders):
            rot[i] = Q.from_euler(angles[i], seq, degrees=degrees)
        return cls(skeleton, rot, rate, **kwargs)

    # ------------------------------------------------------------------ interop
    def to_dataframe(self, layout: str = "wide", rotations: str = "quaternion", degrees: bool = True):
        """The motion as a :class:`pandas.DataFrame` (needs pandas: ``pip install "mocapflow[interop]"``).

        Parameters
        ----------
        layout : {"wide", "long"}
            ``"wide"``: one row per frame, columns ``frame``, ``time`` (s), then per joint
            ``"<joint>.w" ".x" ".y" ".z"`` (quaternion) or ``"<joint>.<axis>"`` for each axis of its
            Euler order (``"Hips.Z", "Hips.X", "Hips.Y"`` for ``"ZXY"``), then
            ``"<joint>.tx" ".ty" ".tz"`` for each joint with a translation (skeleton unit).
            ``"long"``: one row per frame and joint, columns ``frame``, ``time``, ``joint``, then
            ``w x y z`` or ``order X Y Z`` (the angle about each axis in the joint's own order), and
            ``tx ty tz`` (NaN for joints without a translation) when the motion has translations.
        rotations : {"quaternion", "euler"}
            Unit quaternions (scalar first) or intrinsic Euler angles in each joint's order
            (:meth:`euler`, unwrapped over time).
        degrees : bool, default True
            Euler angles in degrees (else radians); ignored for quaternions.
        """
        if layout not in ("wide", "long"):
            raise ParameterError(f"layout must be 'wide' or 'long'; got {layout!r}")
        if rotations not in ("quaternion", "euler"):
            raise ParameterError(f"rotations must be 'quaternion' or 'euler'; got {rotations!r}")
        from mocapflow.display.optional import require

        pd = require("pandas", "Motion.to_dataframe")
        names, n, j = self.skeleton.names, self.n_frames, self.n_joints
        if rotations == "quaternion":
            per_joint = [self.rotations[i] for i in range(j)]
            parts = [["w", "x", "y", "z"]] * j
        else:
            per_joint = [self.euler(i, degrees=degrees) for i in range(j)]
            parts = [list(order) for order in self.skeleton.orders]
        frames, times = np.arange(n), self.times
        if layout == "wide":
            data: dict[str, np.ndarray] = {"frame": frames, "time": times}
            for i in range(j):
                for k, part in enumerate(parts[i]):
                    data[f"{names[i]}.{part}"] = per_joint[i][:, k]
            for i in sorted(self.translations):
                for k, axis in enumerate("xyz"):
                    data[f"{names[i]}.t{axis}"] = self.translations[i][:, k]
            return pd.DataFrame(data)
        data = {"frame": np.tile(frames, j), "time": np.tile(times, j),
                "joint": pd.Categorical(np.repeat(np.asarray(names, dtype=object), n), categories=names)}
        values = np.concatenate(per_joint, axis=0) if j else np.zeros((0, 4 if rotations == "quaternion" else 3))
        if rotations == "quaternion":
            for k, part in enumerate("wxyz"):
                data[part] = values[:, k]
        else:
            data["order"] = np.repeat(np.asarray(self.skeleton.orders, dtype=object), n)
            for axis in "XYZ":   # each Tait-Bryan order names every axis once
                data[axis] = np.concatenate([per_joint[i][:, parts[i].index(axis)] for i in range(j)]) \
                    if j else np.zeros(0)
        if self.translations:
            t = np.full((j, n, 3), np.nan)
            for i, v in self.translations.items():
                t[i] = v
            for k, axis in enumerate("xyz"):
                data[f"t{axis}"] = t[:, :, k].reshape(-1)
        return pd.DataFrame(data)

    @classmethod
    def from_arrays(cls, rotations, *, rate: float, skeleton: Skeleton | None = None, joints=None,
                    parents=None, offsets=None, sequence: str | None = None, degrees: bool = False,
                    scalar_first: bool = True, translations: dict | None = None, start: float = 0.0,
                    name: str = "", up_axis: str | None = None, unit: str = "") -> "Motion":
        """A motion from frame-major arrays, as other tools hold them.

        Parameters
        ----------
        rotations : array_like, shape (N, J, 4) or (N, J, 3)
            Local joint rotations per frame: unit quaternions (NaN rows for missing frames), or Euler
            angles when ``sequence`` is given.
        rate : float
            Frames per second (Hz).
        skeleton : Skeleton, optional
            The joints; else one is built from ``joints``, ``parents`` and ``offsets``.
        joints : list of str, optional
            Joint names (default ``"J0"``, ``"J1"``...).
        parents : array_like of int, shape (J,), optional
            Parent index per joint, ``-1`` for a root (default: every joint a root).
        offsets : array_like, shape (J, 3), optional
            Rest offsets in the parent's frame (default zeros), in ``unit``.
        sequence : str, optional
            Intrinsic Euler sequence of ``rotations`` (scipy names, e.g. ``"ZXY"``); also the joints'
            order of a skeleton built here.
        degrees : bool, default False
            Euler angles in degrees.
        scalar_first : bool, default True
            Quaternions ``[w, x, y, z]``; ``False`` for ``[x, y, z, w]`` (scipy's ``as_quat()``).
        translations : dict of str or int -> array (N, 3), optional
            Local joint positions replacing the rest offsets (the root translation at least).
        start, name, up_axis
            As in :class:`Motion`.
        unit : str, optional
            Length unit of a skeleton built here.
        """
        rot = float_array(rotations, name="rotations")
        degrees = flag(degrees, name="degrees")
        scalar_first = flag(scalar_first, name="scalar_first")
        rate = rate_hz(rate)
        width = 3 if sequence is not None else 4
        if rot.ndim != 3 or rot.shape[2] != width:
            what = "Euler angles (frames, joints, 3)" if width == 3 else "quaternions (frames, joints, 4)"
            raise ParameterError(f"rotations must be {what}; got shape {rot.shape}")
        n, j = rot.shape[:2]
        if skeleton is None:
            names = [f"J{i}" for i in range(j)] if joints is None else [str(x) for x in joints]
            if len(names) != j:
                raise ParameterError(f"joints must name the {j} joints of rotations; got {len(names)} names")
            skeleton = Skeleton(names, np.full(j, -1) if parents is None else parents,
                                np.zeros((j, 3)) if offsets is None else offsets,
                                orders=[sequence.upper()] * j if sequence is not None else [], unit=unit)
        elif joints is not None or parents is not None or offsets is not None:
            raise ParameterError("give either skeleton or joints/parents/offsets, not both")
        if len(skeleton) != j:
            raise ParameterError(f"rotations hold {j} joints but the skeleton has {len(skeleton)}")
        if sequence is not None:
            q = np.full((n, j, 4), np.nan)
            good = ~np.isnan(rot).any(axis=-1)
            if np.isinf(rot).any():
                raise ParameterError("Euler angles must be finite or NaN (missing)")
            if good.any():
                q[good] = _q().from_euler(rot[good], sequence.upper(), degrees=degrees)
        else:
            q = rot if scalar_first else rot[..., [3, 0, 1, 2]]
            good = ~np.isnan(q).any(axis=-1)
            norm = np.linalg.norm(q, axis=-1)
            bad = good & ~(np.abs(norm - 1.0) <= 1e-6)
            if bad.any():
                f, i = (int(v[0]) for v in np.nonzero(bad))
                raise ParameterError(f"rotations must be unit quaternions (or NaN rows); frame {f}, joint "
                                     f"{skeleton.names[i]!r} has norm {norm[f, i]:.6g}")
        return cls(skeleton, np.ascontiguousarray(q.transpose(1, 0, 2)), rate, start=start,
                   translations=translations, name=name, up_axis=up_axis)

    # ------------------------------------------------------------------ kinematics
    def world_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (N, J, 4) and positions (N, J, 3) of every joint."""
        Q = _q()
        sk = self.skeleton
        n, j = self.n_frames, len(sk)
        rot = np.empty((n, j, 4))
        pos = np.empty((n, j, 3))
        for i in range(j):
            p = int(sk.parents[i])
            local_t = self.translations.get(i)
            if local_t is None:
                local_t = np.broadcast_to(sk.offsets[i], (n, 3))
            if p < 0:
                rot[:, i] = self.rotations[i]
                pos[:, i] = local_t
            else:
                rot[:, i] = Q.multiply(rot[:, p], self.rotations[i])
                pos[:, i] = pos[:, p] + _rotate(rot[:, p], local_t)
        return rot, pos

    def world_positions(self) -> np.ndarray:
        """Joint world positions (N, J, 3) by forward kinematics."""
        return self.world_transforms()[1]

    def end_site_positions(self) -> np.ndarray:
        """World positions (N, E, 3) of the skeleton's end sites."""
        rot, pos = self.world_transforms()
        sites = self.skeleton.end_sites
        out = np.empty((self.n_frames, len(sites), 3))
        for k, s in enumerate(sites):
            out[:, k] = pos[:, s.parent] + _rotate(rot[:, s.parent], np.asarray(s.offset, float))
        return out

    def resample(self, rate: float, interpolation: str = "slerp") -> "Motion":
        """The motion at ``rate`` Hz over the same span: rotations by ``interpolation``
        (``slerp``, ``squad``, ``nearest``...), translations linearly.

        Parameters
        ----------
        rate : float
            The new frame rate in Hz.
        interpolation : str
            How rotations are interpolated: ``"slerp"``, ``"squad"``, ``"nearest"``, ...

        Returns
        -------
        Motion
        """
        rate = rate_hz(rate)
        if self.n_frames < 2:
            raise ParameterError("cannot resample a motion of fewer than 2 frames")
        rots = np.stack([self.channel(i).resample(rate, interpolation).values for i in range(self.n_joints)])
        trans = {k: VectorChannel(v, rate=self.rate, start=self.start).resample(rate).values
                 for k, v in self.translations.items()}
        return Motion(self.skeleton, rots, rate, start=self.start, translations=trans, name=self.name,
                      up_axis=self.up_axis)

    # ------------------------------------------------------------------ editing
    def slice_frames(self, first: int, stop: int | None = None) -> "Motion":
        """Frames ``first:stop`` as a new motion (start time shifted accordingly).

        Parameters
        ----------
        first : int
            The first frame kept.
        stop : int, optional
            The frame after the last one kept; ``None`` for the end.

        Returns
        -------
        Motion
        """
        sl = slice(first, stop)
        return Motion(self.skeleton, self.rotations[:, sl].copy(), self.rate,
                      start=self.start + (range(self.n_frames)[sl].start if self.n_frames else 0) / self.rate,
                      translations={k: v[sl].copy() for k, v in self.translations.items()}, name=self.name,
                      up_axis=self.up_axis)

    def reoriented(self, up: str = "z") -> "Motion":
        """The motion in a world frame whose vertical axis is ``up``.

        Each root's rotation is pre-multiplied by the 90-degree turn of
        :func:`mocapflow.data.axes.reorientation_quaternion` and its translation (or
        offset) rotated with it, so every world position ``p`` becomes ``R @ p``; the
        local rotations of the other joints, and the skeleton, are unchanged.

        Parameters
        ----------
        up : {"x", "y", "z"}
            The vertical axis of the new frame.

        Returns
        -------
        Motion
        """
        up = check_up_axis(up)
        if self.up_axis is None:
            raise ParameterError("the motion's up axis is unknown; set motion.up_axis first")
        turn = reorientation_quaternion(self.up_axis, up)
        R = reorientation(self.up_axis, up)
        rotations = self.rotations.copy()
        translations = {k: v.copy() for k, v in self.translations.items()}
        for r in self.skeleton.roots:
            rotations[r] = _q().multiply(turn, rotations[r])
            local = translations.get(r)
            if local is None:
                local = np.broadcast_to(self.skeleton.offsets[r], (self.n_frames, 3))
            translations[r] = local @ R.T
        return Motion(self.skeleton, rotations, self.rate, start=self.start, translations=translations,
                      name=self.name, up_axis=up)

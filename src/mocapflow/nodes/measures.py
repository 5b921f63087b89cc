"""Measuring nodes: distances between motions (eqs. 9, 10), tables, joint positions."""

from __future__ import annotations

from typing import Annotated

import numpy as np

from mocapflow.analysis import distance as dq
from mocapflow.data.markers import Markers
from mocapflow.data.motion import Motion
from mocapflow.data.params import Params
from mocapflow.data.table import Table
from mocapflow.data.wavelets import CompressedMotion
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, node


@node("mocapflow.measure.distance", category="measure", title="Distance")
def distance(reference: Annotated[Motion, Doc("the motion measured against")],
             estimate: Annotated[Motion, Doc("a motion of the same joints and frames")],
             params: Annotated[Params | None, Doc("a sweep's entry, written as columns")] = None,
             kept: Annotated[int | None, Doc("coefficients kept per joint, written as the column kept")] = None,
             label: Annotated[str, Doc("written in the 'method' column, e.g. lifting-hard")] = "") -> Table:
    """Per joint: ``D_eq10`` = mean of d_q² (eq. 10, rad²), ``sum_dq`` = Σ d_q (rad) and the largest
    d_q in degrees, with d_q(a, b) = arccos|Re(a b⁻¹)| (eq. 9, half the rotation angle between them).

    A sweep's parameters are added as columns, and ``kept`` (coefficients a compression kept,
    per joint) as the column ``kept``."""
    if reference.rotations.shape != estimate.rotations.shape:
        raise ParameterError(f"Distance: the motions differ in shape: {reference.rotations.shape} and "
                             f"{estimate.rotations.shape} (joints, frames, 4)")
    d = dq(reference.rotations, estimate.rotations)                  # (J, N) radians
    extra = {} if kept is None else {"kept": int(kept)}
    return Table({**(params or {}), "method": label, "recording": reference.name, "joint": name,
                  "frames": int(d.shape[1]), **_measures(d[j]), **extra}
                 for j, name in enumerate(reference.skeleton.names))


def _measures(d: np.ndarray) -> dict:
    """``D_eq10``, ``sum_dq`` and ``max_dq_deg`` of one joint's per-sample distances (radians)."""
    return {"D_eq10": float(np.mean(d ** 2)), "sum_dq": float(np.sum(d)),
            "max_dq_deg": float(np.rad2deg(np.max(d)))}


@node("mocapflow.measure.compression", category="measure", title="Compression quality")
def compression(reference: Annotated[Motion, Doc("the original motion")],
                compressed: Annotated[CompressedMotion, Doc("the output of Compress")],
                params: Annotated[Params | None, Doc("a sweep's entry, written as columns")] = None,
                label: Annotated[str, Doc("written in the 'method' column")] = "lifting") -> Table:
    """Per joint: the distances (eqs. 9, 10) of the reconstruction from the encoded bytes to the
    reference (``D_eq10``, ``sum_dq``) and of the exact reconstruction (``*_exact``, before
    quantisation), the coefficients kept (``kept``: 3 scalars per quaternion, as for the
    Euler baselines), the share kept, and the stream's bytes (``nbytes``, all joints)."""
    c = compressed.compressed
    exact = dq(reference.rotations, compressed.to_motion(quantised=False).rotations)
    coded = dq(reference.rotations, compressed.to_motion(quantised=True).rotations)
    n_kept = np.broadcast_to(c.n_kept, (len(reference.skeleton),))
    share = np.broadcast_to(c.kept_share, (len(reference.skeleton),))
    nbytes = compressed.nbytes
    rows = []
    for j, name in enumerate(reference.skeleton.names):
        m = _measures(exact[j])
        rows.append({**(params or {}), "method": label, "recording": reference.name, "joint": name,
                     "frames": int(exact.shape[1]), **_measures(coded[j]),
                     "D_eq10_exact": m["D_eq10"], "sum_dq_exact": m["sum_dq"],
                     "kept": int(3 * (c.decomposition.coarse.shape[-2] + n_kept[j])),
                     "kept_share": float(share[j]), "nbytes": int(nbytes),
                     "bytes_per_s": float(nbytes / (reference.n_frames / reference.rate))})
    return Table(rows)


@node("mocapflow.measure.merge", category="measure", title="Merge tables")
def merge(a: Annotated[Table, Doc("the first rows")], b: Annotated[Table | None, Doc("then these")] = None,
          c: Annotated[Table | None, Doc("then these")] = None, d: Annotated[Table | None, Doc("then these")] = None,
          e: Annotated[Table | None, Doc("then these")] = None, f: Annotated[Table | None, Doc("then these")] = None,
          g: Annotated[Table | None, Doc("then these")] = None, h: Annotated[Table | None, Doc("the last rows")] = None
          ) -> Table:
    """Concatenate up to eight tables (rows of ``a`` first); unconnected inputs are skipped."""
    out = Table()
    for t in (a, b, c, d, e, f, g, h):
        if t is not None:
            out.extend(t.rows)
    return out


@node("mocapflow.measure.add_columns", category="measure", title="Add columns")
def add_columns(table: Annotated[Table, Doc("the rows to extend")],
                params: Annotated[Params | None, Doc("a sweep's entry, added as columns")] = None,
                columns: Annotated[str, Doc("name=value pairs separated by ';'")] = "") -> Table:
    """Add constant columns (and a sweep's parameters) in front of every row."""
    values: dict = dict(params or {})
    for clause in filter(None, (c.strip() for c in columns.split(";"))):
        name, eq, value = clause.partition("=")
        if not eq or not name.strip():
            raise ParameterError(f"Add columns: {clause!r} must look like name=value")
        values[name.strip()] = value.strip()
    return table.with_columns(**values)


@node("mocapflow.kinematics.positions", category="measure", title="Joint positions (FK)")
def joint_positions(motion: Annotated[Motion, Doc("skeleton and rotations to pose")]) -> Markers:
    """Forward kinematics: the world position of every joint over time, as labelled markers
    (in the skeleton's length unit)."""
    return Markers(motion.skeleton.names, motion.world_positions(), motion.rate, start=motion.start,
                   unit=motion.skeleton.unit, up_axis=motion.up_axis)

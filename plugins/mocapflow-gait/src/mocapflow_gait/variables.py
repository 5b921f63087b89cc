"""The names of gait curves, the standard panels, and where each curve comes from in a file.

A curve variable is named ``"{Joint}{Quantity}.{plane}"``: Joint in ``Pelvis``,
``Hip``, ``Knee``, ``Ankle``, ``FootProgress``; Quantity in ``Angles``, ``Moment``,
``Power``; plane in ``sagittal``, ``frontal``, ``transverse`` (``KneeAngles.sagittal``
is knee flexion). The side (``"L"``/``"R"``) is a column of the tables, not part
of the name.

Plug-in Gait (Vicon) stores its model outputs as C3D points, read by mocapflow as
vector channels named ``{side}{Joint}{Quantity}`` (``LKneeAngles``; some Vicon
versions add a ``V``: ``LKneeAnglesV``; a ``Subject:`` prefix is ignored), whose
components X, Y, Z are the sagittal, frontal and transverse planes. Angles are in
degrees, moments in N.mm, powers in W. PiG's joint power is one number, the total
power of the joint, stored in the Z component (X and Y are zero, checked on
``vicon_PiG_Motion3_FF.c3d``); it is named ``{Joint}Power.sagittal`` here and drawn
in the sagittal column, as Vicon Polygon does. The foot progression angle is the
Z component of ``FootProgressAngles`` (``FootProgressAngles.transverse``).

OpenSim inverse kinematics coordinates (``knee_angle_r``...) map onto the same
names by :data:`OPENSIM_COORDINATES`, with a sign per side so that they read as
Plug-in Gait's do (OpenSim's knee angle is negative in flexion; its pelvis angles
are in the lab's frame, PiG's per side). Pelvis coordinates belong to both sides.
Other channels keep their own name as variable.
"""

from __future__ import annotations

import re

__all__ = ["SIDES", "JOINTS", "QUANTITIES", "PLANES", "variable", "KINEMATIC_PANEL", "KINETIC_PANEL",
           "GPS_VARIABLES", "TITLES", "PIG_COMPONENTS", "pig_variable", "OPENSIM_COORDINATES",
           "opensim_variable"]

SIDES = ("L", "R")
"""Left and right, as the tables' ``side`` column holds them."""
JOINTS = ("Pelvis", "Hip", "Knee", "Ankle", "FootProgress")
"""The joints (and segments) a variable name starts with."""
QUANTITIES = ("Angles", "Moment", "Power")
"""What a variable measures: angles (deg), moments (N.mm/kg), powers (W/kg)."""
#: Planes in the order of Plug-in Gait's X, Y, Z components.
PLANES = ("sagittal", "frontal", "transverse")


def variable(joint: str, quantity: str, plane: str) -> str:
    """The variable name of one curve: ``variable("Knee", "Angles", "sagittal") == "KneeAngles.sagittal"``.

    Parameters
    ----------
    joint : str
        The joint (``"Knee"``, ``"Hip"``, ...).
    quantity : str
        ``"Angles"``, ``"Moment"`` or ``"Power"``.
    plane : {"sagittal", "frontal", "transverse"}
        The plane.

    Returns
    -------
    str
    """
    return f"{joint}{quantity}.{plane}"


def _row(joint: str, quantity: str) -> list[str]:
    return [variable(joint, quantity, p) for p in PLANES]


#: The 4 x 3 kinematic panel: rows ``(title, [sagittal, frontal, transverse])``. The ankle's
#: transverse cell holds the foot progression angle, as in the clinical panel.
KINEMATIC_PANEL: list[tuple[str, list[str]]] = [
    ("Pelvis", _row("Pelvis", "Angles")),
    ("Hip", _row("Hip", "Angles")),
    ("Knee", _row("Knee", "Angles")),
    ("Ankle", [variable("Ankle", "Angles", "sagittal"), variable("Ankle", "Angles", "frontal"),
               variable("FootProgress", "Angles", "transverse")]),
]

#: The kinetic panel: per joint a moment row ``(title, [sagittal, frontal, transverse])`` and a
#: power row whose frontal and transverse cells are None (power is one number per joint).
KINETIC_PANEL: list[tuple[str, list[str | None]]] = [
    row for joint in ("Hip", "Knee", "Ankle")
    for row in ((f"{joint} moment", _row(joint, "Moment")),
                (f"{joint} power", [variable(joint, "Power", "sagittal"), None, None]))
]

#: The nine kinematic variables of the Gait Profile Score (Baker et al. 2009, Gait & Posture 30(3),
#: 265-269): pelvic tilt, obliquity, rotation; hip flexion, abduction, rotation; knee flexion;
#: ankle dorsiflexion; foot progression.
GPS_VARIABLES: list[str] = _row("Pelvis", "Angles") + _row("Hip", "Angles") + [
    variable("Knee", "Angles", "sagittal"), variable("Ankle", "Angles", "sagittal"),
    variable("FootProgress", "Angles", "transverse")]

#: Human titles of the panel variables (figure axes, tables).
TITLES: dict[str, str] = {
    "PelvisAngles.sagittal": "Pelvic tilt", "PelvisAngles.frontal": "Pelvic obliquity",
    "PelvisAngles.transverse": "Pelvic rotation",
    "HipAngles.sagittal": "Hip flexion", "HipAngles.frontal": "Hip adduction",
    "HipAngles.transverse": "Hip rotation",
    "KneeAngles.sagittal": "Knee flexion", "KneeAngles.frontal": "Knee varus",
    "KneeAngles.transverse": "Knee rotation",
    "AnkleAngles.sagittal": "Ankle dorsiflexion", "AnkleAngles.frontal": "Ankle inversion",
    "AnkleAngles.transverse": "Ankle rotation",
    "FootProgressAngles.transverse": "Foot progression",
    **{variable(j, "Moment", p): f"{j} {t} moment" for j in ("Hip", "Knee", "Ankle")
       for p, t in zip(PLANES, ("extensor", "abductor", "rotator"))},
    **{variable(j, "Power", "sagittal"): f"{j} power" for j in ("Hip", "Knee", "Ankle")},
}

#: Plug-in Gait channel quantity -> the components it has, as (component index, plane).
PIG_COMPONENTS: dict[str, list[tuple[int, str]]] = {
    "Angles": list(enumerate(PLANES)),
    "Moment": list(enumerate(PLANES)),
    "Power": [(2, "sagittal")],
}

_PIG = re.compile(r"^(?:.*:)?([LR])(" + "|".join(JOINTS) + r")(Angles|Moment|Power)V?$")


def pig_variable(channel: str) -> tuple[str, str, list[tuple[int, str]]] | None:
    """Side, ``{Joint}{Quantity}`` and components of a Plug-in Gait channel name, or None.

    Parameters
    ----------
    channel : str
        A channel name (a ``Subject:`` prefix is dropped).

    Returns
    -------
    tuple or None
        ``(side, variable, [(component index, plane), ...])``.

    Examples
    --------
    >>> pig_variable("Helen:LKneeAnglesV")[:2], pig_variable("RAnklePower")[2], pig_variable("LAbsAnkleAngleV")
    (('L', 'KneeAngles'), [(2, 'sagittal')], None)
    """
    m = _PIG.match(channel)
    if not m:
        return None
    side, joint, quantity = m.groups()
    return side, joint + quantity, PIG_COMPONENTS[quantity]


#: OpenSim coordinate (without its ``_r``/``_l`` suffix) -> (variable, sign on the left, sign on the right).
#: OpenSim's ground frame has X forward, Y up, Z to the right, and the pelvis turns about Z (tilt), X
#: (list), Y (rotation) in that order: a positive tilt lifts the front (posterior tilt), a positive
#: list lifts the left side, a positive rotation brings the right side forward. Plug-in Gait counts
#: anterior tilt, the side's own rise and the side's own forward rotation as positive. The legs'
#: coordinates are mirrored by the model already; only the knee counts flexion as negative.
OPENSIM_COORDINATES: dict[str, tuple[str, float, float]] = {
    "pelvis_tilt": ("PelvisAngles.sagittal", -1.0, -1.0),
    "pelvis_list": ("PelvisAngles.frontal", 1.0, -1.0),
    "pelvis_rotation": ("PelvisAngles.transverse", -1.0, 1.0),
    "hip_flexion": ("HipAngles.sagittal", 1.0, 1.0),
    "hip_adduction": ("HipAngles.frontal", 1.0, 1.0),
    "hip_rotation": ("HipAngles.transverse", 1.0, 1.0),
    "knee_angle": ("KneeAngles.sagittal", -1.0, -1.0),
    "ankle_angle": ("AnkleAngles.sagittal", 1.0, 1.0),
}


def opensim_variable(coordinate: str) -> list[tuple[str, str, float]]:
    """``(side, variable, sign)`` for each side an OpenSim coordinate belongs to.

    ``knee_angle_r`` -> ``[("R", "KneeAngles.sagittal", -1.0)]``; a pelvis coordinate belongs
    to both sides, with the sign of each; any other coordinate keeps its name
    (``subtalar_angle_l`` -> ``[("L", "subtalar_angle", 1.0)]``, ``lumbar_extension`` -> both sides).

    Parameters
    ----------
    coordinate : str
        An OpenSim coordinate name.

    Returns
    -------
    list of (str, str, float)

    Examples
    --------
    >>> opensim_variable("knee_angle_r"), opensim_variable("pelvis_list")
    ([('R', 'KneeAngles.sagittal', -1.0)], [('L', 'PelvisAngles.frontal', 1.0), ('R', 'PelvisAngles.frontal', -1.0)])
    """
    m = re.match(r"^(.*)_([rl])$", coordinate)
    base, sides = (m.group(1), (m.group(2).upper(),)) if m else (coordinate, SIDES)
    name, left, right = OPENSIM_COORDINATES.get(base, (base, 1.0, 1.0))
    return [(side, name, left if side == "L" else right) for side in sides]

"""Well-known joint names: a version-3 ``.mfc`` header writes a name of this table as one number.

The skeletons that most motion files use (the CMU BVH and ASF/AMC conversions, Mixamo and
HumanIK, Biovision's BVH) repeat the same few hundred joint names; each costs 5-9 bytes
of compressed text, 150-300 bytes a skeleton, as much as a second of 30 Hz samples of a clip.
A name found here is written as its index (one byte for the first 64). The table is part of the
stream format: entries may be appended, never changed or reordered (``docs/codec.md``).
A namespace prefix (``mixamorig:``, anything up to a name's last colon) is split off before the
look-up and written once per run of names that share it (:mod:`mocapflow.io.codec_format`).
"""

from __future__ import annotations

__all__ = ["NAMES", "INDEX"]

_SIDES = ("Left", "Right")


def _sided(*stems: str) -> list[str]:
    return [side + stem for stem in stems for side in _SIDES]


def _fingers(prefix: str) -> list[str]:
    return [f"{side}{prefix}{finger}{k}" for finger in ("Thumb", "Index", "Middle", "Ring", "Pinky")
            for k in range(1, 5) for side in _SIDES]


NAMES: tuple[str, ...] = tuple(dict.fromkeys([
    # the trunk, as CMU's BVH, Mixamo, HumanIK and Biovision name it
    "Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head", "LowerBack", "Chest", "Chest2",
    "HeadTop_End", "Head_End", "root", "Root", "Pelvis", "Hip", "Reference",
    # limbs
    *_sided("UpLeg", "Leg", "Foot", "ToeBase", "Shoulder", "Arm", "ForeArm", "Hand"),
    "LHipJoint", "RHipJoint", "LThumb", "RThumb", "LFingers", "RFingers",
    *_sided("FingerBase", "HandIndex1", "Hip", "Knee", "Ankle", "Toe", "Collar", "Elbow", "Wrist",
            "Hand_End", "Toe_End", "Eye", "HandThumb1", "ForeArmRoll", "ArmRoll", "UpLegRoll", "LegRoll",
            "FootHeel", "HandIndex", "HandThumb", "Foot_End", "Finger", "Thigh", "Shin", "Clavicle"),
    "lowerback", "lowerneck", "lhand", "rhand", "Chest3", "Chest4", "Neck2", "Spine4",
    # CMU's ASF/AMC skeleton and its end sites
    "lhipjoint", "lfemur", "ltibia", "lfoot", "ltoes", "rhipjoint", "rfemur", "rtibia", "rfoot", "rtoes",
    "upperback", "thorax", "upperneck", "head", "lclavicle", "lhumerus", "lradius", "lwrist", "lfingers",
    "lthumb", "rclavicle", "rhumerus", "rradius", "rwrist", "rfingers", "rthumb",
    "ltoes_end", "rtoes_end", "head_end", "lfingers_end", "lthumb_end", "rfingers_end", "rthumb_end",
    # Mixamo's and HumanIK's fingers
    *_fingers("Hand"), *_fingers("InHand"),
    "End Site", "EndSite", "Site",
]))
"""The table, index 0 first; append only."""

INDEX: dict[str, int] = {name: i for i, name in enumerate(NAMES)}
"""Each name's index in :data:`NAMES`."""

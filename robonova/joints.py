"""The robot's 18 joints, once: names, groups, sides, gait-table column indices.

Every joint value in robonova is the thesis's variable θ of that joint, in radians, and every
array of joint values is in ``NAMES`` order (the K-K table's order: head, left arm, right arm,
left leg, right leg). Everything else imports the names from here (docs/model.md, "Joints").
"""

from __future__ import annotations

from collections.abc import Sequence

from .errors import UnknownName

#: the head's joints, θ1h and θ2h
HEAD: tuple[str, ...] = ("head_yaw", "head_pitch")
#: one arm's joints without the side prefix, θ1..θ3
ARM: tuple[str, ...] = ("shoulder_pitch", "shoulder_roll", "elbow")
#: one leg's joints without the side prefix, θ4..θ8 (the analytic IK's output order)
LEG: tuple[str, ...] = ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")

SIDES: tuple[str, str] = ("left", "right")
PREFIX: dict[str, str] = {"left": "l", "right": "r"}
#: the K-K table's side sign s: +1 left, -1 right
SIGN: dict[str, int] = {"left": 1, "right": -1}
KINDS: dict[str, tuple[str, ...]] = {"arm": ARM, "leg": LEG}


def limb_joints(limb: str) -> tuple[str, ...]:
    """The joints of ``"left_leg"``, ``"right_arm"``, ... in chain order."""
    side, _, kind = limb.partition("_") if isinstance(limb, str) else ("", "", "")
    if side not in PREFIX or kind not in KINDS:
        raise UnknownName(f"no limb {limb!r}; limbs: {', '.join(LIMBS)}")
    return tuple(f"{PREFIX[side]}_{j}" for j in KINDS[kind])


#: the four limbs, legs first
LIMBS: tuple[str, ...] = ("left_leg", "right_leg", "left_arm", "right_arm")

NAMES: tuple[str, ...] = (HEAD + limb_joints("left_arm") + limb_joints("right_arm")
                          + limb_joints("left_leg") + limb_joints("right_leg"))
COUNT = len(NAMES)
INDEX: dict[str, int] = {name: i for i, name in enumerate(NAMES)}


def columns(names: Sequence[str]) -> list[int]:
    """Indices of ``names`` in ``NAMES`` (a joint array's columns)."""
    try:
        return [INDEX[n] for n in names]
    except KeyError as e:
        raise KeyError(f"no joint {e.args[0]!r}; joints: {', '.join(NAMES)}") from None


#: each leg's columns in a joint array, hip roll first
LEG_COLUMNS: dict[str, list[int]] = {side: columns(limb_joints(f"{side}_leg")) for side in SIDES}
#: every leg column, left leg first (the optimiser's order)
LEGS: tuple[str, ...] = limb_joints("left_leg") + limb_joints("right_leg")

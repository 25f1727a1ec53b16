"""The Mixamo humanoid skeleton: 65 joints, their names, parents and rest offsets.

Offsets are in metres for a character about 1.75 m tall, with the Y axis up and the
character facing +Z, the convention of Mixamo's glTF exports. Each offset is the joint's
rest translation relative to its parent.
"""

from __future__ import annotations

from dataclasses import dataclass

MIXAMO_PREFIX = "mixamorig:"

FINGERS = ("Thumb", "Index", "Middle", "Ring", "Pinky")


@dataclass(frozen=True)
class RigJoint:
    name: str
    parent: str | None
    offset: tuple[float, float, float]


def _side(side: str, sign: float) -> list[RigJoint]:
    """Arm, hand, fingers and leg of one side; sign=+1 for Left (+X), -1 for Right."""
    s = sign
    joints = [
        RigJoint(f"{side}Shoulder", "Spine2", (0.06 * s, 0.13, 0.0)),
        RigJoint(f"{side}Arm", f"{side}Shoulder", (0.12 * s, 0.0, 0.0)),
        RigJoint(f"{side}ForeArm", f"{side}Arm", (0.27 * s, 0.0, 0.0)),
        RigJoint(f"{side}Hand", f"{side}ForeArm", (0.25 * s, 0.0, 0.0)),
    ]
    for i, finger in enumerate(FINGERS):
        # Thumb starts forward and low; the others spread across the palm.
        if finger == "Thumb":
            base = (0.025 * s, -0.01, 0.03)
        else:
            base = (0.09 * s, 0.0, 0.03 - 0.02 * (i - 1))
        parent = f"{side}Hand"
        for k in range(1, 5):
            name = f"{side}Hand{finger}{k}"
            offset = base if k == 1 else (0.028 * s, 0.0, 0.0)
            joints.append(RigJoint(name, parent, offset))
            parent = name
    joints += [
        RigJoint(f"{side}UpLeg", "Hips", (0.09 * s, -0.06, 0.0)),
        RigJoint(f"{side}Leg", f"{side}UpLeg", (0.0, -0.42, 0.0)),
        RigJoint(f"{side}Foot", f"{side}Leg", (0.0, -0.40, 0.0)),
        RigJoint(f"{side}ToeBase", f"{side}Foot", (0.0, -0.07, 0.12)),
        RigJoint(f"{side}Toe_End", f"{side}ToeBase", (0.0, 0.0, 0.06)),
    ]
    return joints


def mixamo_joints() -> list[RigJoint]:
    """The 65 joints in a parent-before-child order (the order of Mixamo's skins)."""
    joints = [
        RigJoint("Hips", None, (0.0, 0.95, 0.0)),
        RigJoint("Spine", "Hips", (0.0, 0.10, 0.0)),
        RigJoint("Spine1", "Spine", (0.0, 0.12, 0.0)),
        RigJoint("Spine2", "Spine1", (0.0, 0.13, 0.0)),
        RigJoint("Neck", "Spine2", (0.0, 0.16, 0.0)),
        RigJoint("Head", "Neck", (0.0, 0.09, 0.02)),
        RigJoint("HeadTop_End", "Head", (0.0, 0.20, 0.0)),
    ]
    joints += _side("Left", 1.0)
    joints += _side("Right", -1.0)
    return joints

"""How the catalog hands' joints couple: linkages and tendons written as ``follower = m * leader + b``.

Derivations and checks: docs/catalog-notes.md.
"""

from __future__ import annotations


def robotiq_2f_couplings(right_sign: float) -> dict[str, tuple[str, float, float]]:
    """Both Robotiq 2F grippers are two parallelograms driven by ``finger_joint``.

    In each, the inner knuckle stays parallel to the outer knuckle and the inner finger (the pad) keeps
    its orientation; the signs follow the joint axes in the file (derived and checked in the notes:
    loop-closure gap 0 mm over the range). ``right_sign`` is how the right outer knuckle follows the
    left one: +1 in the 85 (mirrored axes), -1 in the 140 (same axes).
    """
    s = right_sign
    if s > 0:  # 85: inner knuckles turn with their outer knuckle, inner fingers against it
        return {"right_outer_knuckle_joint": ("finger_joint", 1.0, 0.0),
                "left_inner_knuckle_joint": ("finger_joint", 1.0, 0.0),
                "left_inner_finger_joint": ("finger_joint", -1.0, 0.0),
                "right_inner_knuckle_joint": ("finger_joint", 1.0, 0.0),
                "right_inner_finger_joint": ("finger_joint", -1.0, 0.0)}
    # 140: finger_joint's axis is -x, every other joint's is +x in the body frames
    return {"right_outer_knuckle_joint": ("finger_joint", -1.0, 0.0),
            "left_inner_knuckle_joint": ("finger_joint", -1.0, 0.0),
            "left_inner_finger_joint": ("finger_joint", 1.0, 0.0),
            "right_inner_knuckle_joint": ("finger_joint", -1.0, 0.0),
            "right_inner_finger_joint": ("finger_joint", 1.0, 0.0)}


def robotiq_3f_couplings() -> dict[str, tuple[str, float, float]]:
    """robosuite's tendon equalities, 0.5 j1 + 0.5 j2 = 0 and 0.5 j2 - j3 = 0 per finger (MuJoCo holds
    a tendon equality at its length at qpos0, here 0): j2 = -j1, j3 = -0.5 j1. The scissor equality
    (polycoef 0 -1) gives palm_finger_2 = -palm_finger_1."""
    out: dict[str, tuple[str, float, float]] = {"palm_finger_2_joint": ("palm_finger_1_joint", -1.0, 0.0)}
    for f in ("finger_1", "finger_2", "finger_middle"):
        out[f"{f}_joint_2"] = (f"{f}_joint_1", -1.0, 0.0)
        out[f"{f}_joint_3"] = (f"{f}_joint_1", -0.5, 0.0)
    return out


#: The Robotiq 3-finger's proximal joints: one motor each (robosuite's dexterous variant, the real gripper).
ROBOTIQ_3F_LEADERS = ("finger_1_joint_1", "finger_2_joint_1", "finger_middle_joint_1")


def jaco_couplings(fingers: tuple[str, ...]) -> dict[str, tuple[str, float, float]]:
    """robosuite's tendon equality 0.4 j - 0.4 j_distal held at its qpos0 length (refs 1.1 and -0.5):
    0.4 (j - 1.1) - 0.4 (j_distal + 0.5) = 0, i.e. j_distal = j - 1.6 (the distal phalanx keeps its
    orientation while the proximal one closes)."""
    return {f"joint_{f}_distal": (f"joint_{f}", 1.0, -1.6) for f in fingers}


#: Shadow hand: tendon T_xxJ1c, 0.00705 J0 - 0.00805 J1 within +-0.001, couples the distal joint J0 to
#: the middle joint J1 (the one the actuator drives): J0 = (0.00805 / 0.00705) J1.
_SHADOW_J0 = 0.00805 / 0.00705


def shadow_couplings(fingers: tuple[str, ...]) -> dict[str, tuple[str, float, float]]:
    return {f"robot0:{f}J0": (f"robot0:{f}J1", _SHADOW_J0, 0.0) for f in fingers}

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
    """The scissor equality (polycoef 0 -1): palm_finger_2 = -palm_finger_1. The phalanges: see
    :func:`robotiq_3f_locks`."""
    return {"palm_finger_2_joint": ("palm_finger_1_joint", -1.0, 0.0)}


def robotiq_3f_locks() -> dict[str, float]:
    """Each finger as it closes onto an object until its first phalanx is stopped: straight, turning
    about joint 1 only (joints 2 and 3 at 0, the file's lower limits). robosuite's tendon equalities
    (0.5 j1 + 0.5 j2 = 0, 0.5 j2 - j3 = 0 at qpos0: j2 = -j1, j3 = -0.5 j1) model the free motion of
    its MuJoCo finger and leave the file's own 0..pi limits for every j1 > 0; with them the middle
    phalanx folds out past the distal pad and entered the object at 54-65 % of IK solutions. The
    real gripper's later phase (the middle phalanx closing once the first is blocked, a wrap) is not
    modelled: the hand grasps with its distal pads (docs/catalog-notes.md)."""
    return {f"{f}_joint_{j}": 0.0 for f in ("finger_1", "finger_2", "finger_middle") for j in (2, 3)}


#: The Robotiq 3-finger's proximal joints: one motor each (robosuite's dexterous variant, the real gripper).
ROBOTIQ_3F_LEADERS = ("finger_1_joint_1", "finger_2_joint_1", "finger_middle_joint_1")


def jaco_locks(fingers: tuple[str, ...]) -> dict[str, float]:
    """The distal phalanges at 0, their lower limit, as they stay until the proximal phalanx meets the
    object. robosuite's tendon equality 0.4 j - 0.4 j_distal held at its qpos0 length (refs 1.1 and
    -0.5) gives j_distal = j - 1.6, which the file's distal limits 0..2 refuse over the whole proximal
    range 0..1.51: MuJoCo holds the distal at that limit, so its one value in the limits is 0."""
    return {f"joint_{f}_distal": 0.0 for f in fingers}


#: Shadow hand: tendon T_xxJ1c, 0.00705 J0 - 0.00805 J1 within +-0.001, couples the distal joint J0 to
#: the middle joint J1 (the one the actuator drives): J0 = (0.00805 / 0.00705) J1.
_SHADOW_J0 = 0.00805 / 0.00705


def shadow_couplings(fingers: tuple[str, ...]) -> dict[str, tuple[str, float, float]]:
    return {f"robot0:{f}J0": (f"robot0:{f}J1", _SHADOW_J0, 0.0) for f in fingers}

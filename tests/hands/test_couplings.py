"""Mimic tags naming joints that do not exist: read by a unique prefixed match, refused when ambiguous,
and never dropped silently (``Hand.info["warnings"]``)."""

from __future__ import annotations

import numpy as np
import pytest

from unigrasp.errors import HandFormatError
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import HandOptions

LINK = '<link name="{n}"><collision><geometry><box size="0.01 0.01 0.04"/></geometry></collision></link>'
JOINT = """<joint name="{j}" type="revolute"><parent link="palm"/><child link="{n}"/><origin xyz="{x} 0 0.02"/>
<axis xyz="0 1 0"/><limit lower="0" upper="1" effort="1" velocity="1"/>{mimic}</joint>"""


def _urdf(joints: dict[str, str], extra: str = "") -> bytes:
    """Two fingers on a palm; ``joints`` maps each finger's joint name to its mimic tag ('' for none)."""
    body = [LINK.format(n="palm")]
    for k, (j, mimic) in enumerate(joints.items()):
        body += [LINK.format(n=f"f{k}"), JOINT.format(j=j, n=f"f{k}", x=0.03 * (k - 0.5), mimic=mimic)]
    return f'<robot name="r">{"".join(body)}{extra}</robot>'.encode()


def _load(text: bytes) -> object:
    return load_hand(text, HandOptions(fingers=("f0", "f1")), filename="r.urdf")


def test_unprefixed_mimic_is_read_as_the_one_prefixed_joint() -> None:
    hand = _load(_urdf({"robotiq_finger_joint": "", "robotiq_right_joint":
                        '<mimic joint="finger_joint" multiplier="-1" offset="0.1"/>'}))
    assert hand.dof == 1  # the coupling is kept, not dropped
    assert hand.joints[1].mimic == ("robotiq_finger_joint", -1.0, 0.1)
    q = hand.joint_positions(np.array([0.05]))
    assert q["robotiq_right_joint"] == pytest.approx(-0.05 + 0.1)
    warnings = hand.info["warnings"]
    assert isinstance(warnings, list) and len(warnings) == 2
    assert "'finger_joint'" in warnings[0] and "'robotiq_finger_joint'" in warnings[0]
    # and the follower's own limits (0..1) hold the leader to 0..0.1
    assert hand.upper[0] == pytest.approx(0.1) and "narrowed" in warnings[1]


def test_ambiguous_suffix_is_refused_naming_the_candidates() -> None:
    text = _urdf({"left_finger_joint": "", "right_finger_joint": "",
                  "third": '<mimic joint="finger_joint"/>'})
    with pytest.raises(HandFormatError, match="left_finger_joint, right_finger_joint"):
        load_hand(text, HandOptions(fingers=("f0", "f1", "f2")), filename="r.urdf")


def test_a_suffix_must_follow_a_prefix_separator() -> None:
    """'joint1' is not 'xjoint1': no match, so the tag is ignored -- with a warning, not silently."""
    hand = _load(_urdf({"xjoint1": "", "b": '<mimic joint="joint1"/>'}))
    assert hand.dof == 2
    assert hand.joints[1].mimic is None
    assert ["ignored" in w and "'joint1'" in w for w in hand.info["warnings"]] == [True]  # type: ignore[union-attr]


def test_coupling_to_a_locked_joint_is_dropped_with_a_warning() -> None:
    hand = load_hand(_urdf({"a": "", "b": '<mimic joint="a"/>', "c": ""}),
                     HandOptions(fingers=("f1", "f2"), lock_joints={"a": 0.2}), filename="r.urdf")
    assert [j.name for j in hand.joints] == ["b", "c"] and hand.joints[0].mimic is None
    assert any("coupling b -> a dropped" in w for w in hand.info["warnings"])  # type: ignore[union-attr]


def test_a_clean_hand_has_no_warnings() -> None:
    hand = _load(_urdf({"a": "", "b": '<mimic joint="a"/>'}))
    assert hand.info["warnings"] == [] and hand.dof == 1

"""The pad rule counts every shape of the tip link: a finger whose tip is a cylinder carrying a pad box
presses with the box, not with the cylinder face the box sticks out past."""

from __future__ import annotations

import numpy as np
import pytest

import unigrasp.hands.model.loader as loader
import unigrasp.hands.model.pads as pads

R, PAD = 0.01, 0.003  # cylinder radius, pad thickness (m)
TIP = f"""
    <collision><origin xyz="0 0 0.03"/><geometry><cylinder radius="{R}" length="0.06"/></geometry></collision>
    <collision><origin xyz="{R + PAD / 2 - 0.0005} 0 0.05"/><geometry><box size="{PAD + 0.001} 0.012 0.02"/></geometry>
    </collision>"""
URDF = f"""<?xml version="1.0"?>
<robot name="padded">
  <link name="palm"><collision><geometry><box size="0.12 0.03 0.01"/></geometry></collision></link>
  <link name="left">{TIP}</link>
  <link name="right">{TIP}</link>
  <joint name="jl" type="prismatic"><parent link="palm"/><child link="left"/><origin xyz="-0.04 0 0.005"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.02" effort="1" velocity="1"/></joint>
  <joint name="jr" type="prismatic"><parent link="palm"/><child link="right"/>
    <origin xyz="0.04 0 0.005" rpy="0 0 3.14159265"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.02" effort="1" velocity="1"/></joint>
</robot>
"""


def _protrusion(hand: object) -> float:
    """Largest height of a tip vertex within 3 cm of the contact above the pad plane (how deep the tip's
    own shapes go into a flat object the pad touches)."""
    worst = 0.0
    for k, f in enumerate(hand.fingers):  # type: ignore[attr-defined]
        v = np.asarray(hand.link_meshes[f.tip_link].vertices)  # type: ignore[attr-defined]
        c, n = hand.tip_offsets[k], hand.tip_normals[k]  # type: ignore[attr-defined]
        near = np.linalg.norm(v - c, axis=1) < pads.PAD_CLEAR_RADIUS_M
        worst = max(worst, float(((v[near] - c) @ n).max()))
    return worst


def test_the_pad_box_is_the_contact() -> None:
    hand = loader.load_hand(URDF.encode(), filename="padded.urdf")
    assert np.allclose(hand.tip_offsets[:, 0], R + PAD, atol=1e-6)  # on the box's outer face
    assert np.allclose(hand.tip_normals, [[1.0, 0.0, 0.0]] * 2, atol=1e-6)
    assert _protrusion(hand) <= 1e-6


def test_as_one_shape_the_tip_would_press_with_the_cylinder(monkeypatch: pytest.MonkeyPatch) -> None:
    """What the rule prevents (and what the test above would catch): the cylinder point nearest the grasp
    centre, with the pad box 2.5 mm proud of it."""
    monkeypatch.setattr(pads, "_shape_labels", lambda mesh: np.zeros(len(mesh.faces), dtype=int))
    hand = loader.load_hand(URDF.encode(), filename="padded.urdf")
    assert np.all(hand.tip_offsets[:, 0] < R + 1e-3)
    assert _protrusion(hand) > pads.PAD_CLEAR_TOL_M

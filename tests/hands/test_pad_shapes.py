"""The pad rule: a finger whose tip is a cylinder carrying a pad box presses with the box, not with the
cylinder face the box sticks out past; curling fingers press with the pads they were built with."""

from __future__ import annotations

import numpy as np
import pytest

import unigrasp.hands.model.loader as loader
import unigrasp.hands.model.pads as pads
from unigrasp.hands.sources.procedural import generate_gripper, sample_spec
from unigrasp.hands.sources.procedural_spec import pad_contacts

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


def test_the_box_leads_even_when_the_tip_is_one_shape(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the per-shape clear test (the whole tip one shape), the pad is still the box: of the faces
    that face the closing direction it is the patch that leads (the old rule, nearest point to the grasp
    centre, took the cylinder with the box 2.5 mm proud of it)."""
    monkeypatch.setattr(pads, "_shape_labels", lambda mesh: np.zeros(len(mesh.faces), dtype=int))
    hand = loader.load_hand(URDF.encode(), filename="padded.urdf")
    assert np.allclose(hand.tip_offsets[:, 0], R + PAD, atol=1e-6)
    assert _protrusion(hand) <= 1e-6


def _curling(step: int) -> list[int]:
    return [i for i in range(0, 2000, step) if sample_spec(i).family == "revolute"]


@pytest.mark.parametrize("seed", _curling(50))
def test_pads_of_curling_fingers_are_the_generators_pads(seed: int) -> None:
    """Procedural grippers with curling fingers know their pads: the automatic rule finds them. A box pad
    exactly (its face's middle, its normal); a sphere pad where it faces the closing motion, at most 20
    degrees and 4 mm from the generator's +x point (the rule the closing motion replaced, nearest point
    to the grasp centre at the central configuration, missed by up to 90 degrees and 9 cm)."""
    spec = sample_spec(seed)
    name, urdf = generate_gripper(seed)
    hand = loader.load_hand(urdf.encode(), filename=f"{name}.urdf")
    points, normals = pad_contacts(spec)
    angle = np.degrees(np.arccos(np.clip(np.einsum("ki,ki->k", hand.tip_normals, normals), -1.0, 1.0)))
    dist = np.linalg.norm(hand.tip_offsets - points, axis=1)
    if spec.pad_shape == "box":
        assert angle.max() < 1.0 and dist.max() < 5e-4, (angle, dist)
    else:
        assert angle.max() < 20.0 and dist.max() < 4e-3, (angle, dist)


def test_the_distal_pad_point_is_on_the_same_face_towards_the_fingertip() -> None:
    """The pad box spans z 40..60 mm of the tip frame, its contact at the middle (z 50 mm): the distal point
    is on the same face (x = R + PAD, normal +x), DISTAL_EDGE_M short of its end (z 60 mm), a few mm
    from the contact; a trimesh query (no code shared) puts it on the tip's surface."""
    import trimesh

    hand = loader.load_hand(URDF.encode(), filename="padded.urdf")
    d = np.asarray(hand.distal_offsets)
    assert np.allclose(d[:, 0], R + PAD, atol=1e-6) and np.allclose(d[:, 1], 0.0, atol=1e-6)
    end = 0.06 - pads.DISTAL_EDGE_M
    assert np.all(d[:, 2] > 0.05 + pads.DISTAL_MIN_SHIFT_M - 1e-9) and np.all(d[:, 2] <= end + 1e-9), d[:, 2]
    assert np.all(d[:, 2] >= end - 2 * pads.DISTAL_STEP_M), d[:, 2]
    for k, f in enumerate(hand.fingers):
        _, dist, _ = trimesh.proximity.closest_point(hand.link_meshes[f.tip_link], d[k][None])
        assert dist[0] < 1e-6


def test_a_given_contact_frame_gets_the_distal_point_of_its_face() -> None:
    """A contact frame given at registration lower on the pad box (z 45 mm) ends at the same distal point."""
    from unigrasp.hands.model.options import ContactFrameSpec, HandOptions

    auto = loader.load_hand(URDF.encode(), filename="padded.urdf")
    spec = HandOptions(contact_frames={t: ContactFrameSpec((R + PAD, 0.0, 0.045), (1.0, 0.0, 0.0))
                                       for t in ("left", "right")})
    hand = loader.load_hand(URDF.encode(), filename="padded.urdf", options=spec)
    assert np.allclose(hand.tip_offsets[:, 2], 0.045)
    assert np.allclose(hand.distal_offsets, auto.distal_offsets, atol=pads.DISTAL_STEP_M)


def test_a_sphere_pad_rolls_towards_the_fingertip() -> None:
    """A procedural gripper with sphere pads: each rolled frame is the pad normal turned ROLL_DEG towards the
    fingertip's end (in the plane of the pad normal and that direction), at a point of the tip's surface
    (a trimesh query, no code shared) that faces that way, a few mm from the contact towards the end."""
    import trimesh

    seed = 3
    assert sample_spec(seed).pad_shape == "sphere"
    name, urdf = generate_gripper(seed)
    hand = loader.load_hand(urdf.encode(), filename=f"{name}.urdf")
    p, n = hand.rolled_frames
    tips = [f.tip_link for f in hand.fingers]
    ends = pads.end_directions(hand.tree, tips, hand.tip_offsets, hand.tip_normals, hand.central)
    for k, tip in enumerate(tips):
        n0 = hand.tip_normals[k]
        assert np.degrees(np.arccos(np.clip(n[k] @ n0, -1, 1))) == pytest.approx(pads.ROLL_DEG, abs=1e-6)
        assert abs(n[k] @ np.cross(n0, ends[k])) < 1e-9  # turned within the plane of n0 and the end direction
        assert n[k] @ ends[k] > 0
        _, dist, face = trimesh.proximity.closest_point(hand.link_meshes[tip], p[k][None])
        assert dist[0] < 1e-6
        assert hand.link_meshes[tip].face_normals[face[0]] @ n[k] > np.cos(np.radians(pads.ROLL_NORMAL_DEG + 5.0))
        shift = p[k] - hand.tip_offsets[k]
        assert 1e-3 < np.linalg.norm(shift) < pads.ROLL_MAX_SHIFT_M and shift @ ends[k] > 0


def test_a_box_pad_tips_onto_its_end_edge() -> None:
    """The pad box of the padded gripper has no round end: turned towards the fingertip's end, it touches with
    the edge where its pad face meets its end face (trimesh: the point is on both faces' planes, at the pad's
    centre line), and the turned normal lies between those faces' normals (an edge touches with any normal
    between them)."""
    hand = loader.load_hand(URDF.encode(), filename="padded.urdf")
    p, n = hand.rolled_frames
    box_top = 0.05 + 0.01  # the box's centre height + half its length: its end face (the tip's end is +z)
    for k in range(2):
        assert p[k] == pytest.approx([R + PAD, 0.0, box_top], abs=1e-6)
        assert n[k] @ [1.0, 0.0, 0.0] == pytest.approx(np.cos(np.radians(pads.ROLL_DEG)), abs=1e-6)
        assert n[k] @ [0.0, 0.0, 1.0] == pytest.approx(np.sin(np.radians(pads.ROLL_DEG)), abs=1e-6)
        v = np.asarray(hand.link_meshes[hand.fingers[k].tip_link].vertices)
        assert (v @ n[k]).max() <= p[k] @ n[k] + 1e-9  # nothing of the tip is past the plane it touches


def test_a_long_flat_pad_and_a_corner_do_not_roll(monkeypatch: pytest.MonkeyPatch) -> None:
    """A pad whose end edge is farther than ROLL_MAX_SHIFT_M from the contact (4 cm) keeps its contact frame,
    and so does a tip that meets the turned plane with one corner only (a pyramid's apex, not an edge)."""
    long_tip = TIP.replace('length="0.06"', 'length="0.12"').replace('0.012 0.02', '0.012 0.08')
    long_tip = long_tip.replace('0.05"/><geometry><box', '0.08"/><geometry><box')
    hand = loader.load_hand(URDF.replace(TIP, long_tip).encode(), filename="long.urdf")
    p, n = hand.rolled_frames
    assert np.allclose(p, hand.tip_offsets) and np.allclose(n, hand.tip_normals)
    monkeypatch.setattr(pads, "ROLL_MAX_SHIFT_M", 0.05)  # the same pad does tip onto its edge, 4 cm away
    p = pads.rolled_pad_frames(hand.tree, hand.link_meshes, [f.tip_link for f in hand.fingers], hand.tip_offsets,
                               hand.tip_normals, hand.central)[0]
    assert np.allclose(np.linalg.norm(p - hand.tip_offsets, axis=1), 0.04, atol=1e-6)
    import trimesh

    apex = trimesh.Trimesh([[0, -0.01, 0], [0, 0.01, 0], [0.01, 0, 0.01], [0, 0, 0.02]],
                           [[0, 1, 2], [0, 2, 3], [1, 3, 2], [0, 3, 1]])
    turned = np.array([np.cos(np.radians(30)), 0.0, np.sin(np.radians(30))])
    h = apex.vertices @ turned
    assert pads._edge_point(apex, apex.vertices[h >= h.max() - pads.ROLL_TIE_M], np.zeros(3), turned) is None

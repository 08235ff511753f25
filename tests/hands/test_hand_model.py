"""The hand model: fingers, tip frames, configurations, surface clouds, cuts and couplings."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import trimesh

from unigrasp.constants import N_POINTS
from unigrasp.errors import HandFormatError
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import ContactFrameSpec, HandOptions
from unigrasp.hands.model.pads import pad_mesh, tip_centroids
from unigrasp.hands.sources.catalog import catalog_bundle, load_catalog_hand

INERTIAL = '<inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>'


def _link(name: str, box: str | None = "0.02 0.02 0.02", xyz: str = "0 0 0") -> str:
    shape = f'<origin xyz="{xyz}"/><geometry><box size="{box}"/></geometry>'
    geom = "" if box is None else f"<collision>{shape}</collision><visual>{shape}</visual>"
    return f'<link name="{name}">{INERTIAL}{geom}</link>'


def two_finger_urdf(mimic: str = "", extra_joint: str = "", continuous: bool = False) -> str:
    """A parallel gripper: palm box, two prismatic jaws with pads at z = 0.1 m, along y."""
    ltype = "continuous" if continuous else "prismatic"
    llimit = "" if continuous else '<limit lower="0" upper="0.05" effort="1" velocity="1"/>'
    return f"""<robot name="jaws">
  {_link("palm", "0.1 0.04 0.02")}
  {_link("left", "0.02 0.01 0.1", "0 0 0.05")}
  {_link("right", "0.02 0.01 0.1", "0 0 0.05")}
  {_link("left_tip", "0.02 0.01 0.02")}
  {_link("right_tip", "0.02 0.01 0.02")}
  <joint name="left_joint" type="{ltype}"><parent link="palm"/><child link="left"/>
    <origin xyz="0 -0.06 0.01"/><axis xyz="0 1 0"/>{llimit}</joint>
  <joint name="right_joint" type="prismatic"><parent link="palm"/><child link="right"/>
    <origin xyz="0 0.06 0.01"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.05" effort="1" velocity="1"/>{mimic}</joint>
  <joint name="left_pad" type="fixed"><parent link="left"/><child link="left_tip"/><origin xyz="0 0.01 0.1"/></joint>
  <joint name="right_pad" type="fixed"><parent link="right"/><child link="right_tip"/>
    <origin xyz="0 -0.01 0.1"/></joint>
  {extra_joint}
</robot>"""


def _load(text: str, options: HandOptions | None = None):  # type: ignore[no-untyped-def]
    return load_hand(text.encode(), options, filename="hand.urdf")


def test_fingers_tips_and_default_contact_frames() -> None:
    hand = _load(two_finger_urdf())
    assert [f.tip_link for f in hand.fingers] == ["left_tip", "right_tip"]
    assert [f.joints for f in hand.fingers] == [("left_joint",), ("right_joint",)]
    p, n = hand.tip_frames(hand.central)
    # Contact points lie on the inner faces of the pads; normals face each other along y.
    assert p[0, 0, 1] == pytest.approx(-0.06 + 0.025 + 0.01 + 0.005, abs=1e-9)
    assert p[0, 1, 1] == pytest.approx(0.06 - 0.025 - 0.01 - 0.005, abs=1e-9)
    np.testing.assert_allclose(n[0], [[0, 1, 0], [0, -1, 0]], atol=1e-9)


def test_a_joint_moving_only_a_marker_is_no_finger() -> None:
    """A motor joint whose link carries a 1 mm sphere (TIAGo's Hey5 hand has three) is not a third finger;
    the loader says so. A small real fingertip (5 mm) still is one."""
    def motor(size: str) -> str:
        return (f'<link name="motor">{INERTIAL}<collision><geometry><box size="{size}"/></geometry></collision>'
                '</link><joint name="motor_joint" type="revolute"><parent link="palm"/><child link="motor"/>'
                '<axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>')

    hand = _load(two_finger_urdf(extra_joint=motor("0.002 0.002 0.002")))
    assert [f.tip_link for f in hand.fingers] == ["left_tip", "right_tip"]
    assert any("motor_joint" in w and "not a finger" in w for w in hand.info["warnings"])  # type: ignore[attr-defined]
    hand = _load(two_finger_urdf(extra_joint=motor("0.005 0.005 0.005")))
    assert "motor" in [f.tip_link for f in hand.fingers]


def test_contact_frame_override_and_finger_order() -> None:
    opts = HandOptions(fingers=("right_tip", "left_tip"), finger_names=("r", "l"),
                       contact_frames={"left_tip": ContactFrameSpec((0.0, 0.0, 0.01), (0.0, 2.0, 0.0))})
    hand = _load(two_finger_urdf(), opts)
    assert [f.name for f in hand.fingers] == ["r", "l"]
    np.testing.assert_allclose(hand.tip_offsets[1], [0, 0, 0.01])
    np.testing.assert_allclose(hand.tip_normals[1], [0, 1, 0])


def test_mimic_follows_leader_and_bad_mimic_is_dropped(caplog: pytest.LogCaptureFixture) -> None:
    hand = _load(two_finger_urdf(mimic='<mimic joint="left_joint" multiplier="1" offset="0"/>'))
    assert hand.dof == 1 and hand.tree.independent == ["left_joint"]
    q = hand.joint_positions(np.array([0.03]))
    assert q == {"left_joint": 0.03, "right_joint": 0.03}
    p, _ = hand.tip_frames(np.array([[0.0], [0.05]]))
    gap = p[:, 1, 1] - p[:, 0, 1]
    np.testing.assert_allclose(gap, [0.09, 0.09 - 0.1], atol=1e-9)  # both jaws close together
    with caplog.at_level(logging.WARNING):
        hand = _load(two_finger_urdf(mimic='<mimic joint="no_such_joint"/>'))
    assert hand.dof == 2 and "does not exist" in caplog.text


def test_continuous_joint_limits_and_configurations() -> None:
    hand = _load(two_finger_urdf(continuous=True))
    k = hand.tree.independent.index("left_joint")
    assert (hand.lower[k], hand.upper[k]) == pytest.approx((-np.pi, np.pi))
    C = hand.configurations()
    assert C.shape == (1 + 4, 2)
    np.testing.assert_allclose(C[0], hand.central)
    assert {tuple(r) for r in C[1:]} == {(a, b) for a in (hand.lower[0], hand.upper[0]) for b in (hand.lower[1],
                                                                                                   hand.upper[1])}


def test_configurations_capped_seeded_and_include_extremes() -> None:
    hand = load_catalog_hand("allegro")
    C = hand.configurations()
    assert C.shape == (65, 16)
    corners = C[1:]
    assert any(np.array_equal(r, hand.lower) for r in corners)
    assert any(np.array_equal(r, hand.upper) for r in corners)
    assert len({r.tobytes() for r in corners}) == 64
    assert np.all((corners == hand.lower) | (corners == hand.upper))
    again = load_hand(catalog_bundle("allegro"))
    np.testing.assert_array_equal(again.configurations(), C)


def test_surface_clouds_are_metres_in_root_frame() -> None:
    hand = load_catalog_hand("allegro")
    C = hand.configurations()[:5]
    clouds = hand.surface_clouds(C)
    assert clouds.shape == (5, N_POINTS, 3) and np.all(np.isfinite(clouds))
    extent = clouds.max(1) - clouds.min(1)
    assert np.all(extent < 0.4) and np.all(extent.max(1) > 0.1)  # a hand is ~10-30 cm, not mm or km
    # Every point lies on a link surface at that configuration.
    meshes = hand.meshes_at(C[0])
    whole = trimesh.util.concatenate(list(meshes.values()))
    _, dist, _ = trimesh.proximity.closest_point(whole, clouds[0][::16])
    assert dist.max() < 1e-6
    # Spread: FPS leaves no near-duplicates.
    from scipy.spatial import cKDTree

    d, _ = cKDTree(clouds[0]).query(clouds[0], k=2)
    assert d[:, 1].min() > 1e-5


def test_root_link_cut_from_arm() -> None:
    hand = load_catalog_hand("panda-hand")
    assert not any(j.startswith("panda_joint") for j in hand.joint_names)
    assert hand.n_fingers == 2 and hand.palm_link == "panda_hand"
    _R, p = hand.link_poses(hand.central)
    np.testing.assert_allclose(p[0, hand.tree.link_index("panda_hand")], 0.0, atol=1e-12)


def test_lock_and_drop() -> None:
    text = two_finger_urdf()
    hand = _load(text, HandOptions(lock_joints={"left_joint": 0.02}, fingers=("left_tip", "right_tip")))
    assert hand.tree.independent == ["right_joint"]
    assert hand.fingers[0].joints == ()  # a fixed jaw is a valid contact finger
    p, _, J = hand.tip_jacobians(hand.central)
    assert p[0, 0, 1] == pytest.approx(-0.06 + 0.02 + 0.015) and not J[0, 0].any()
    with pytest.raises(HandFormatError, match="at least 2 contact fingers"):
        _load(text, HandOptions(drop_links=("left",)))
    with pytest.raises(HandFormatError, match="not a link"):
        _load(text, HandOptions(drop_links=("nope",)))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (HandOptions(fingers=("missing_tip", "left_tip")), "no link named"),
        (HandOptions(root_link="elsewhere"), "root_link"),
        (HandOptions(contact_frames={"palm": ContactFrameSpec((0, 0, 0), (0, 0, 1))}), "not a fingertip"),
        (HandOptions(contact_frames={"left_tip": ContactFrameSpec((0, 0, 0), (0, 0, 0))}), "non-zero"),
        (HandOptions(finger_names=("a",)), "finger_names"),
        (HandOptions(couplings={"left_joint": ("nope", 1.0, 0.0)}), "not movable"),
    ],
)
def test_bad_options_are_clear_errors(options: HandOptions, message: str) -> None:
    with pytest.raises(HandFormatError, match=message):
        _load(two_finger_urdf(), options)


def test_malformed_descriptions() -> None:
    no_limit = two_finger_urdf().replace('<limit lower="0" upper="0.05" effort="1" velocity="1"/>', "", 1)
    with pytest.raises(HandFormatError):
        _load(no_limit)
    one_finger = """<robot name="one">""" + _link("palm") + _link("f") + """
      <joint name="j" type="revolute"><parent link="palm"/><child link="f"/><axis xyz="0 0 1"/>
      <limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"""
    with pytest.raises(HandFormatError, match="at least 2"):
        _load(one_finger)
    floating = two_finger_urdf().replace('type="prismatic"', 'type="floating"', 1)
    with pytest.raises(HandFormatError):
        _load(floating)


def test_hand_from_zip_bundle_with_mesh(tmp_path: Path) -> None:
    import zipfile

    mesh = trimesh.creation.box(extents=(0.02, 0.01, 0.02))
    stl = mesh.export(file_type="stl")
    text = two_finger_urdf().replace('<box size="0.02 0.01 0.02"/>', '<mesh filename="package://jaws/meshes/pad.stl"/>')
    archive = tmp_path / "jaws.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("jaws/urdf/jaws.urdf", text)
        z.writestr("jaws/meshes/pad.stl", stl)
    hand = load_hand(archive)
    assert hand.link_meshes["left_tip"].faces.shape == (12, 3)
    _p, n = hand.tip_frames(hand.central)
    np.testing.assert_allclose(n[0, 0], [0, 1, 0], atol=1e-9)


@pytest.mark.parametrize("name", ["allegro", "allegro-3f", "panda-hand", "wsg-50", "pr2-gripper", "robotiq-2f-85",
                                  "robotiq-2f-140", "robotiq-3f", "jaco-3f", "kinova-2f", "sawyer-gripper",
                                  "shadow", "shadow-3f"])
def test_catalog_contact_frames_sit_on_pads_and_face_the_grasp(name: str) -> None:
    """Each contact point is on its tip's surface. Two fingers: the pads face each other head on. More:
    each pad faces the way its contact moves when the hand closes (finite differences of FK on the
    spread of the contacts, not the loader's Jacobian rule), within 35 degrees."""
    hand = load_catalog_hand(name)
    p, n = hand.tip_frames(hand.central)
    meshes = hand.meshes_at(hand.central)
    for k, f in enumerate(hand.fingers):
        _, d, _ = trimesh.proximity.closest_point(meshes[f.tip_link], p[0, k][None])
        assert d[0] < 5e-4, f"{f.name} contact is {d[0] * 1e3:.2f} mm off its tip surface"
    if hand.n_fingers == 2:
        to_centre = p[0].mean(0) - p[0]
        cos = np.einsum("ki,ki->k", n[0], to_centre) / np.linalg.norm(to_centre, axis=1)
        assert np.all(cos > 0.95), cos
        return

    # The grasp centre of the rule: the mean of the tips' centroids, each a point fixed on its tip link.
    tips = [hand.link_meshes[f.tip_link] for f in hand.fingers]
    local = tip_centroids([pad_mesh(m) for m in tips])

    def centroids(x: np.ndarray) -> np.ndarray:
        R, t = hand.link_poses(x)
        return np.einsum("bkij,kj->bki", R[:, hand.tip_links], local) + t[:, hand.tip_links]

    x0, h, off = hand.central, 1e-6, []
    centre = centroids(x0)[0].mean(0)
    for k in range(hand.n_fingers):
        def dist(x: np.ndarray, k: int = k) -> np.ndarray:
            return np.linalg.norm(centroids(x)[:, k] - centre, axis=1)

        grad = (dist(x0 + h * np.eye(hand.dof)) - dist(x0 - h * np.eye(hand.dof))) / (2 * h)
        x1 = x0 - 1e-4 * grad / np.linalg.norm(grad)  # this finger closing on the centre, by finite differences
        moved = centroids(x1)[0, k] - centroids(x0)[0, k]
        turned = np.degrees(np.arccos(np.clip(hand.tip_frames(x1)[1][0, k] @ n[0, k], -1.0, 1.0)))
        # A tip that keeps its orientation while closing meets the object head on; one that turns leads
        # with the face its motion points to.
        want = centre - centroids(x0)[0, k] if turned < 1e-3 else moved
        off.append(float(np.degrees(np.arccos(n[0, k] @ want / np.linalg.norm(want)))))
    assert max(off) < 35.0, off

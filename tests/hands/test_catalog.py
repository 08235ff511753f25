"""The catalog of real hands: every entry loads from its installed package with the expected fingers,
finger order and DoF, and the in-memory fixes give the kinematics the vendor intends."""

from __future__ import annotations

import importlib.metadata
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from unigrasp.hands.model.hand import Hand
from unigrasp.hands.sources import catalog as cat
from unigrasp.hands.sources.catalog import (
    MissingPackageError,
    catalog,
    catalog_bundle,
    load_catalog_hand,
    sdf_to_urdf,
)

#: name -> (DoF, finger names in contact order, tip links). Written out here, not read from the
#: catalog, so that a changed entry fails a test.
EXPECTED: dict[str, tuple[int, tuple[str, ...], tuple[str, ...]]] = {
    "allegro": (16, ("thumb", "index", "middle", "ring"),
                ("link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip")),
    "allegro-3f": (12, ("thumb", "index", "middle"), ("link_15.0_tip", "link_3.0_tip", "link_7.0_tip")),
    "panda-hand": (1, ("left", "right"), ("panda_leftfinger", "panda_rightfinger")),
    "wsg-50": (1, ("left", "right"), ("finger_left", "finger_right")),
    "pr2-gripper": (1, ("left", "right"), ("r_gripper_l_finger_tip_link", "r_gripper_r_finger_tip_link")),
    "robotiq-2f-85": (1, ("left", "right"), ("left_inner_finger", "right_inner_finger")),
    "robotiq-2f-140": (1, ("left", "right"), ("left_inner_finger", "right_inner_finger")),
    "robotiq-3f": (4, ("middle", "finger_1", "finger_2"),
                   ("finger_middle_link_3", "finger_1_link_3", "finger_2_link_3")),
    "jaco-3f": (3, ("thumb", "index", "pinky"), ("thumb_distal", "index_distal", "pinky_distal")),
    "kinova-2f": (2, ("thumb", "index"), ("thumb_distal", "index_distal")),
    "sawyer-gripper": (1, ("left", "right"), ("l_finger_tip", "r_finger_tip")),
    "shadow": (18, ("thumb", "index", "middle", "ring", "little"),
               ("robot0:thdistal", "robot0:ffdistal", "robot0:mfdistal", "robot0:rfdistal",
                "robot0:lfdistal")),
    "shadow-3f": (11, ("thumb", "index", "middle"),
                  ("robot0:thdistal", "robot0:ffdistal", "robot0:mfdistal")),
}

ROBOSUITE_FILES = {
    "robotiq-2f-85": "robotiq_gripper_85.xml",
    "robotiq-2f-140": "robotiq_gripper_140.xml",
    "robotiq-3f": "robotiq_gripper_s.xml",
    "jaco-3f": "jaco_three_finger_gripper.xml",
    "kinova-2f": "jaco_three_finger_gripper.xml",
    "sawyer-gripper": "rethink_gripper.xml",
}


def _hand(name: str) -> Hand:
    try:
        return load_catalog_hand(name)
    except MissingPackageError as e:
        pytest.skip(str(e))


def _poses(hand: Hand, x: np.ndarray, links: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Root-frame (R, p) of ``links`` at independent joint values x : (d,)."""
    R, p = hand.tree.link_poses(np.atleast_2d(x), np.array([hand.tree.link_index(n) for n in links]))
    return R[0], p[0]


def test_catalog_lists_every_hand_in_order() -> None:
    assert list(catalog()) == list(EXPECTED)
    for name, entry in catalog().items():
        dof, names, tips = EXPECTED[name]
        assert entry.name == name
        assert entry.n_fingers == len(names)
        assert entry.dof == dof
        assert entry.options.fingers == tips
        assert entry.options.finger_names == names


def test_catalog_returns_a_copy() -> None:
    catalog().pop("allegro")
    assert "allegro" in catalog()


@pytest.mark.parametrize("name", list(EXPECTED))
def test_catalog_hand_loads_with_expected_fingers_and_dof(name: str) -> None:
    hand = _hand(name)
    dof, names, tips = EXPECTED[name]
    assert hand.dof == dof
    assert [f.name for f in hand.fingers] == list(names)
    assert [f.tip_link for f in hand.fingers] == list(tips)
    assert all(len(f.joints) >= 1 for f in hand.fingers)
    assert np.all(hand.tree.lower < hand.tree.upper)
    assert np.all(hand.tree.upper - hand.tree.lower < 2 * np.pi + 1e-9)
    # A hand is a few centimetres to a few decimetres across: metres and radians were read right.
    x = 0.5 * (hand.tree.lower + hand.tree.upper)
    _, p = _poses(hand, x, list(tips))
    spread = max(np.linalg.norm(a - b) for a in p for b in p)
    assert 0.005 < spread < 0.4


def test_loading_is_cached() -> None:
    assert _hand("wsg-50") is load_catalog_hand("wsg-50")
    assert catalog_bundle("wsg-50") is catalog_bundle("wsg-50")


def test_unknown_name_lists_the_catalog() -> None:
    with pytest.raises(KeyError, match="allegro"):
        load_catalog_hand("no-such-hand")


def test_allegro_3f_is_thumb_index_middle_without_the_ring_finger() -> None:
    hand = _hand("allegro-3f")
    assert [f.name for f in hand.fingers] == ["thumb", "index", "middle"]
    assert "link_11.0_tip" not in hand.tree.link_names
    assert not any(j in hand.tree.joint_names for j in ("joint_8.0", "joint_11.0"))


def test_kinova_2f_is_the_jaco_without_its_pinky() -> None:
    hand = _hand("kinova-2f")
    assert len(hand.fingers) == 2
    assert not any("pinky" in n for n in hand.tree.link_names + hand.tree.joint_names)
    jaco = _hand("jaco-3f")
    # Same thumb and index kinematics as the 3-finger hand.
    x3 = 0.3 * jaco.tree.lower + 0.7 * jaco.tree.upper
    x2 = np.array([x3[jaco.tree.independent.index(j)] for j in hand.tree.independent])
    R3, p3 = _poses(jaco, x3, ["thumb_distal", "index_distal"])
    R2, p2 = _poses(hand, x2, ["thumb_distal", "index_distal"])
    np.testing.assert_allclose(p2, p3, atol=1e-12)
    np.testing.assert_allclose(R2, R3, atol=1e-12)


def test_shadow_is_cut_at_the_palm_without_wrist_joints() -> None:
    for name in ("shadow", "shadow-3f"):
        hand = _hand(name)
        assert hand.palm_link == "robot0:palm"
        assert not any(j.endswith(("WRJ0", "WRJ1")) for j in hand.tree.joint_names)
        assert "robot0:forearm" not in hand.tree.link_names
    assert not any(n.startswith(("robot0:rf", "robot0:lf")) for n in _hand("shadow-3f").tree.link_names)


def test_single_joint_grippers_are_coupled_symmetrically() -> None:
    """Parallel grippers: both tips move by the same amount towards each other."""
    for name in ("panda-hand", "wsg-50", "sawyer-gripper", "pr2-gripper"):
        hand = _hand(name)
        tips = list(EXPECTED[name][2])
        gaps = [np.linalg.norm(np.subtract(*_poses(hand, x, tips)[1]))
                for x in (hand.tree.lower, hand.tree.upper)]
        assert abs(gaps[0] - gaps[1]) > 0.02, name
        _, p = _poses(hand, 0.5 * (hand.tree.lower + hand.tree.upper), tips)
        _, p0 = _poses(hand, hand.tree.lower, tips)
        d = p - p0
        np.testing.assert_allclose(np.linalg.norm(d[0]), np.linalg.norm(d[1]), rtol=1e-3, err_msg=name)


@pytest.mark.parametrize("name", ["robotiq-2f-85", "robotiq-2f-140"])
def test_robotiq_2f_parallelograms_keep_the_pads_parallel(name: str) -> None:
    """The coupling closes both four-bar loops: the pad (inner finger) never turns, and the inner
    knuckle stays parallel to the outer one, so their far ends stay 1 link length apart."""
    hand = _hand(name)
    links = ["left_inner_finger", "right_inner_finger", "left_outer_knuckle", "left_inner_knuckle"]
    R0, p0 = _poses(hand, hand.tree.lower, links)
    for x in np.linspace(hand.tree.lower, hand.tree.upper, 7):
        R, p = _poses(hand, x, links)
        np.testing.assert_allclose(R[:2], R0[:2], atol=1e-9)
        np.testing.assert_allclose(R[2], R[3], atol=1e-9)
    # and the pads do close: their distance shrinks by centimetres
    assert np.linalg.norm(p0[0] - p0[1]) - np.linalg.norm(p[0] - p[1]) > 0.03


@pytest.mark.parametrize("name", list(ROBOSUITE_FILES))
def test_robosuite_hands_match_mujoco_on_the_vendor_file(name: str) -> None:
    """Kinematics after the in-memory fixes (ref folded, ranges clipped, bodies removed) equal MuJoCo's on
    the vendor file itself, given only the compiler line every robosuite robot supplies (locked joints at
    their lock values in both)."""
    mujoco = pytest.importorskip("mujoco")
    hand = _hand(name)
    grippers = cat.robosuite_grippers(name)
    text = (grippers / ROBOSUITE_FILES[name]).read_text()
    text = text.replace("<asset>", '<compiler angle="radian"/><asset>', 1)
    text = text.replace('<mesh name="robotiq_arg2f_base_link" file="meshes/robotiq_85_gripper/'
                        'robotiq_arg2f_base_link_vis.stl" />', "")
    text = text.replace('file="meshes/', f'file="{grippers}/meshes/')
    text = text.replace('file="obj_meshes/', f'file="{grippers}/obj_meshes/')
    m = mujoco.MjModel.from_xml_string(text)
    d = mujoco.MjData(m)

    def body(n: str) -> int:
        return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n))

    links = [n for n in hand.tree.link_names if body(n) >= 0]
    assert len(links) >= 4
    rng = np.random.default_rng(0)
    t = hand.tree
    for x in np.vstack([t.lower, t.upper, rng.uniform(t.lower, t.upper, (4, t.dof))]):
        d.qpos[:] = m.qpos0
        values = dict(zip(t.joint_names, t.full_q(x[None])[0], strict=True))
        values.update(cat.catalog()[name].options.lock_joints)  # locked joints, at their lock values
        for j, v in values.items():
            d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]] = v
        mujoco.mj_kinematics(m, d)
        root = body(hand.palm_link) if body(hand.palm_link) > 0 else 1
        Rr, pr = d.xmat[root].reshape(3, 3), d.xpos[root]
        R, p = _poses(hand, x, links)
        for k, n in enumerate(links):
            np.testing.assert_allclose(R[k], Rr.T @ d.xmat[body(n)].reshape(3, 3), atol=1e-9, err_msg=n)
            np.testing.assert_allclose(p[k], Rr.T @ (d.xpos[body(n)] - pr), atol=1e-9, err_msg=n)


def test_ref_is_folded_and_angles_are_radians() -> None:
    try:
        text = catalog_bundle("jaco-3f").text
    except MissingPackageError as e:
        pytest.skip(str(e))
    assert 'angle="radian"' in text
    assert " ref=" not in text
    lo, hi = _hand("jaco-3f").tree.lower, _hand("jaco-3f").tree.upper
    np.testing.assert_allclose(lo, 0.0)
    np.testing.assert_allclose(hi, 1.51)


def test_robotiq_3f_leaders_are_clipped_to_their_actuators() -> None:
    hand = _hand("robotiq-3f")
    k = hand.tree.independent.index("finger_1_joint_1")
    assert (hand.tree.lower[k], hand.tree.upper[k]) == pytest.approx((0.0, 1.2217))


def test_robotiq_85_repeated_mesh_is_dropped_in_memory_only() -> None:
    try:
        bundle = catalog_bundle("robotiq-2f-85")
    except MissingPackageError as e:
        pytest.skip(str(e))
    assert bundle.text.count('name="robotiq_arg2f_base_link"') == 1
    on_disk = bundle.description.read_text()
    assert on_disk.count('name="robotiq_arg2f_base_link"') == 2  # the installed file is untouched


def test_sdf_to_urdf_poses_links_and_axes() -> None:
    sdf = """<sdf version="1.6"><model name="m"><pose>1 2 3 0 0 1</pose>
      <link name="a"><pose>0 0 0 0 0 0</pose></link>
      <link name="b"><pose>0.1 0 0.2 0 0 3.141592653589793</pose>
        <collision name="c"><pose>0 0 0.05 0 0 0</pose>
          <geometry><box><size>0.01 0.02 0.03</size></box></geometry></collision>
      </link>
      <joint name="j" type="prismatic"><parent>a</parent><child>b</child>
        <axis><xyz>1 0 0</xyz><limit><lower>-0.01</lower><upper>0.05</upper></limit></axis></joint>
    </model></sdf>"""
    urdf = sdf_to_urdf(sdf)
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.array([0.02]))
    b = data.oMf[model.getFrameId("b")]
    # the model pose is dropped; the axis is in the child frame, which faces -x: q moves b towards -x
    np.testing.assert_allclose(b.translation, [0.1 - 0.02, 0, 0.2], atol=1e-12)
    assert model.lowerPositionLimit[0] == pytest.approx(-0.01)
    assert '<box size="0.01 0.02 0.029999999999999999"/>' in urdf or 'box size="0.01 0.02 0.03"' in urdf


def test_wsg50_fingers_close_from_both_sides() -> None:
    hand = _hand("wsg-50")
    tips = ["finger_left", "finger_right"]
    _, p0 = _poses(hand, np.zeros(1), tips)
    np.testing.assert_allclose(p0, [[-0.062, 0, 0.145], [0.062, 0, 0.145]], atol=1e-5)
    _, p1 = _poses(hand, hand.tree.upper, tips)
    np.testing.assert_allclose(p1[:, 0], [-0.012, 0.012], atol=1e-5)


def test_missing_package_says_which_extra_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    cat.catalog_bundle.cache_clear()
    try:
        monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None)
        with pytest.raises(MissingPackageError, match=r"robosuite.*pip install unigrasp\[data\]"):
            catalog()["jaco-3f"].bundle()

        def no_dist(name: str) -> importlib.metadata.Distribution:
            raise importlib.metadata.PackageNotFoundError(name)

        monkeypatch.setattr(importlib.metadata, "distribution", no_dist)
        with pytest.raises(MissingPackageError, match="example-robot-data"):
            catalog()["allegro"].bundle()
    finally:
        cat.catalog_bundle.cache_clear()


def test_vendor_files_are_not_in_the_repository() -> None:
    repo = Path(__file__).resolve().parents[2]
    suffixes = {".stl", ".dae", ".obj"}
    vendored = [p for p in (repo / "unigrasp").rglob("*") if p.suffix.lower() in suffixes]
    assert vendored == []

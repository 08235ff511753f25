"""Export round trip: every catalog hand and some procedural grippers, written as a URDF bundle and loaded
back with the exported options, have the same kinematics, fingers, joints and contact frames."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from unigrasp.hands.model.export import URDF_NAME, export_hand, export_options, export_zip, write_export
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import HandOptions, options_from_api
from unigrasp.hands.sources.catalog import MissingPackageError, catalog, load_catalog_hand
from unigrasp.hands.sources.procedural import generate_gripper

PROCEDURAL = (0, 3, 7, 11, 42)


def _catalog_hand(name: str) -> Hand:
    try:
        return load_catalog_hand(name)
    except MissingPackageError as e:
        pytest.skip(str(e))


def _reload(hand: Hand) -> Hand:
    options = options_from_api(export_options(hand))
    return load_hand(export_zip(hand), options, filename="hand.zip")


def _assert_same(a: Hand, b: Hand) -> None:
    assert b.name == a.name
    assert b.tree.independent == a.tree.independent
    assert b.joint_names == a.joint_names
    assert b.dof == a.dof
    assert [f.tip_link for f in b.fingers] == [f.tip_link for f in a.fingers]
    assert [f.joints for f in b.fingers] == [f.joints for f in a.fingers]
    for ja, jb in zip(a.joints, b.joints, strict=True):
        assert (jb.name, jb.type) == (ja.name, ja.type)
        assert jb.lower == pytest.approx(ja.lower, abs=1e-12)
        assert jb.upper == pytest.approx(ja.upper, abs=1e-12)
        assert (jb.mimic is None) == (ja.mimic is None)
        if ja.mimic is not None:
            assert jb.mimic is not None
            assert jb.mimic[0] == ja.mimic[0]
            assert jb.mimic[1:] == pytest.approx(ja.mimic[1:], abs=1e-12)
    assert set(b.tree.link_names) >= set(a.link_meshes)
    rng = np.random.default_rng(0)
    x = np.vstack([a.configurations(), rng.uniform(a.lower, a.upper, size=(32, a.dof))])
    links_a = np.arange(len(a.tree.link_names))
    links_b = np.array([b.tree.link_index(n) for n in a.tree.link_names])
    Ra, pa = a.tree.link_poses(x, links_a)
    Rb, pb = b.tree.link_poses(x, links_b)
    assert np.abs(Ra - Rb).max() < 1e-9
    assert np.abs(pa - pb).max() < 1e-9
    ta, na = a.tip_frames(x)
    tb, nb = b.tip_frames(x)
    assert np.abs(ta - tb).max() < 1e-9
    assert np.abs(na - nb).max() < 1e-9
    for link, mesh in a.link_meshes.items():  # STL is float32: the same surface to ~1e-7 m
        other = b.link_meshes[link]
        assert other.area == pytest.approx(mesh.area, rel=1e-4)
        assert np.abs(other.bounds - mesh.bounds).max() < 1e-6


@pytest.mark.parametrize("name", list(catalog()))
def test_catalog_hand_round_trip(name: str) -> None:
    hand = _catalog_hand(name)
    _assert_same(hand, _reload(hand))


@pytest.mark.parametrize("seed", PROCEDURAL)
def test_procedural_gripper_round_trip(seed: int) -> None:
    name, urdf = generate_gripper(seed)
    hand = load_hand(urdf.encode(), HandOptions(name=name), filename=f"{name}.urdf")
    back = _reload(hand)
    _assert_same(hand, back)


def test_exported_urdf_is_read_by_pinocchio_with_its_mimic_joints() -> None:
    """Pinocchio's own mimic model of the exported file (mimic=True) agrees with our couplings."""
    hand = _catalog_hand("robotiq-2f-85")
    text = export_hand(hand)[URDF_NAME].decode()
    assert text.count("<mimic ") == sum(j.mimic is not None for j in hand.joints) == 5
    model = pin.buildModelFromXML(text, mimic=True)
    data = model.createData()
    x = np.array([0.5 * (hand.lower[0] + hand.upper[0])])
    q = pin.neutral(model)
    q[model.joints[model.getJointId("finger_joint")].idx_q] = x[0]
    pin.framesForwardKinematics(model, data, q)
    R, p = hand.link_poses(x)
    root = data.oMf[model.getFrameId(hand.palm_link)]
    for link in ("left_inner_finger", "right_inner_finger"):
        M = root.actInv(data.oMf[model.getFrameId(link)])
        i = hand.tree.link_index(link)
        assert np.abs(M.translation - p[0, i]).max() < 1e-9
        assert np.abs(M.rotation - R[0, i]).max() < 1e-9


def test_export_of_a_cut_hand_holds_only_the_hand() -> None:
    """The Panda hand is cut out of the arm: the export has no arm link and its root is the hand."""
    hand = _catalog_hand("panda-hand")
    root = etree.fromstring(export_hand(hand)[URDF_NAME])
    links = {el.get("name") for el in root.findall("link")}
    assert "panda_link0" not in links and "panda_hand" in links
    children = {j.find("child").get("link") for j in root.findall("joint")}
    assert sorted(links - children) == ["panda_hand"]


def test_export_is_read_by_yourdfpy() -> None:
    yourdfpy = pytest.importorskip("yourdfpy")
    hand = _catalog_hand("jaco-3f")
    files = export_hand(hand)

    def handler(fname: str) -> str:
        raise AssertionError(f"yourdfpy asked for {fname}")  # meshes are not loaded here

    robot = yourdfpy.URDF.load(io.BytesIO(files[URDF_NAME]), load_meshes=False, build_scene_graph=False,
                               filename_handler=handler)
    assert set(robot.link_map) >= set(hand.link_meshes)
    assert {j.name for j in robot.robot.joints if j.mimic is not None} == {
        j.name for j in hand.joints if j.mimic is not None}


def test_zip_is_deterministic_and_holds_every_mesh() -> None:
    hand = _catalog_hand("sawyer-gripper")
    a, b = export_zip(hand), export_zip(hand)
    assert a == b
    with zipfile.ZipFile(io.BytesIO(a)) as zf:
        names = zf.namelist()
    assert names[0] == URDF_NAME
    assert len([n for n in names if n.endswith(".stl")]) == len(hand.link_meshes)


def test_write_export_to_folder_and_zip(tmp_path: Path) -> None:
    hand = _catalog_hand("kinova-2f")
    written = write_export(hand, tmp_path / "out")
    assert tmp_path / "out" / URDF_NAME in written
    opts = json.loads((tmp_path / "out" / "options.json").read_text())
    assert opts["fingers"] == ["thumb_distal", "index_distal"]
    back = load_hand(tmp_path / "out" / URDF_NAME, options_from_api(opts))
    _assert_same(hand, back)
    z, o = write_export(hand, tmp_path / "k.zip")
    assert z.read_bytes()[:4] == b"PK\x03\x04" and o.name == "k.options.json"


def test_write_export_to_a_urdf_path(tmp_path: Path) -> None:
    hand = _catalog_hand("jaco-3f")
    written = write_export(hand, tmp_path / "jaco.urdf")
    assert {p.name for p in written} >= {"jaco.urdf", "jaco.options.json"}
    opts = options_from_api(json.loads((tmp_path / "jaco.options.json").read_text()))
    _assert_same(hand, load_hand(tmp_path / "jaco.urdf", opts))


def test_yourdfpy_forward_kinematics_of_the_export_equals_ours(tmp_path: Path) -> None:
    """yourdfpy loads the exported folder (meshes included) and, with its own mimic handling, poses every
    link as we do."""
    yourdfpy = pytest.importorskip("yourdfpy")
    hand = _catalog_hand("robotiq-2f-85")
    write_export(hand, tmp_path / "r85")
    robot = yourdfpy.URDF.load(str(tmp_path / "r85" / URDF_NAME), build_scene_graph=True, load_meshes=True)
    assert len(robot.scene.geometry) == len(hand.link_meshes)
    for x in np.linspace(hand.lower, hand.upper, 4):
        robot.update_cfg({j: float(v) for j, v in zip(hand.tree.independent, x, strict=True)})
        R, p = hand.link_poses(x)
        for link in hand.link_meshes:
            T = robot.get_transform(link, hand.palm_link)
            i = hand.tree.link_index(link)
            assert np.abs(T[:3, :3] - R[0, i]).max() < 1e-9 and np.abs(T[:3, 3] - p[0, i]).max() < 1e-9

"""MJCF input: poses agree with MuJoCo itself (ref, meshdir, includes, equalities, drops)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import HandOptions

PALM = '<body name="palm"><geom type="box" size=".02 .02 .02"/>'


def _finger(name: str, x: float, y: float, extra: str = "", geom: str | None = None) -> str:
    g = geom or f'<geom type="box" size=".02 .005 .005" pos="{x / 2.5:.3f} {y / 2.5:.3f} 0"/>'
    return (f'<body name="{name}" pos="{x} {y} 0"><joint name="j{name}" axis="0 0 1" range="0 1.5" {extra}/>'
            f'<body name="{name}_tip" pos="{x / 2:.3f} {y / 2:.3f} 0.01">{g}</body></body>')


def _mjcf(fingers: str, compiler: str = '<compiler angle="radian"/>', asset: str = "", tail: str = "") -> str:
    return f"<mujoco>{compiler}{asset}<worldbody>{PALM}{fingers}</body></worldbody>{tail}</mujoco>"


def _compare_with_mujoco(hand: Hand, text: str, assets: dict[str, bytes] | None = None) -> None:
    """Every body pose of the hand equals MuJoCo's, relative to the root body, at random q."""
    m = mujoco.MjModel.from_xml_string(text, assets or {})
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    root = m.body(hand.palm_link).id
    for x in rng.uniform(hand.lower, hand.upper, size=(5, hand.dof)):
        q = hand.joint_positions(x)
        for name, v in q.items():
            d.qpos[m.jnt_qposadr[m.joint(name).id]] = v
        mujoco.mj_kinematics(m, d)
        R0, p0 = d.xmat[root].reshape(3, 3), d.xpos[root]
        R, p = hand.link_poses(x)
        for b in range(1, m.nbody):
            name = m.body(b).name
            if name not in hand.tree.link_names:
                continue
            i = hand.tree.link_index(name)
            np.testing.assert_allclose(p[0, i], R0.T @ (d.xpos[b] - p0), atol=1e-9)
            np.testing.assert_allclose(R[0, i], R0.T @ d.xmat[b].reshape(3, 3), atol=1e-9)


def _load_text(text: str, tmp_path: Path, options: HandOptions | None = None, files: dict[str, bytes] | None = None
               ) -> Hand:
    for rel, data in (files or {}).items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(data)
    path = tmp_path / "hand.xml"
    path.write_text(text)
    return load_hand(path, options)


def test_joint_ref_and_equality_offsets_match_mujoco(tmp_path: Path) -> None:
    eq = '<equality><joint joint1="jb" joint2="ja" polycoef="0.1 -0.5 0 0 0"/></equality>'
    text = _mjcf(_finger("a", 0.05, 0, 'ref="1.1"') + _finger("b", -0.05, 0, 'ref="0.3"'), tail=eq)
    hand = _load_text(text, tmp_path)
    assert hand.dof == 1 and hand.joints[1].mimic is not None
    # MuJoCo holds jb - 0.3 = 0.1 - 0.5 (ja - 1.1) when the equality is satisfied.
    leader, mult, off = hand.joints[1].mimic
    assert (leader, mult) == ("ja", -0.5) and off == pytest.approx(0.1 + 0.3 + 0.5 * 1.1)
    _compare_with_mujoco(hand, text)


def test_degrees_are_mujocos_default(tmp_path: Path) -> None:
    text = _mjcf(_finger("a", 0.05, 0) + _finger("b", -0.05, 0), compiler="")
    hand = _load_text(text, tmp_path)
    np.testing.assert_allclose(hand.upper, np.deg2rad([1.5, 1.5]))
    _compare_with_mujoco(hand, text)


def test_meshdir_and_same_named_meshes_in_two_folders(tmp_path: Path) -> None:
    small = trimesh.creation.box(extents=(0.01, 0.01, 0.01)).export(file_type="stl")
    big = trimesh.creation.box(extents=(0.03, 0.01, 0.01)).export(file_type="stl")
    asset = '<asset><mesh name="t1" file="a/tip.stl"/><mesh name="t2" file="b/tip.stl"/></asset>'
    fingers = (_finger("a", 0.05, 0, geom='<geom type="mesh" mesh="t1"/>')
               + _finger("b", -0.05, 0, geom='<geom type="mesh" mesh="t2"/>'))
    text = _mjcf(fingers, compiler='<compiler angle="radian" meshdir="meshes"/>', asset=asset)
    hand = _load_text(text, tmp_path, files={"meshes/a/tip.stl": small, "meshes/b/tip.stl": big})
    ext = {n: hand.link_meshes[n].extents[0] for n in ("a_tip", "b_tip")}
    assert ext["a_tip"] == pytest.approx(0.01) and ext["b_tip"] == pytest.approx(0.03)


def test_includes_are_inlined_from_the_bundle(tmp_path: Path) -> None:
    inc = f"<mujoco>{_finger('b', -0.05, 0)}</mujoco>"
    text = _mjcf(_finger("a", 0.05, 0) + '<include file="parts/finger_b.xml"/>')
    hand = _load_text(text, tmp_path, files={"parts/finger_b.xml": inc.encode()})
    assert sorted(f.tip_link for f in hand.fingers) == ["a_tip", "b_tip"]


def test_dropping_a_body_drops_its_joints(tmp_path: Path) -> None:
    text = _mjcf(_finger("a", 0.05, 0) + _finger("b", -0.05, 0) + _finger("c", 0, 0.05))
    hand = _load_text(text, tmp_path, HandOptions(drop_links=("c",)))
    assert hand.tree.independent == ["ja", "jb"] and hand.n_fingers == 2

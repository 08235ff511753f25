"""Fingers that do not touch: with 3 of the Shadow hand's 5 fingers named, the ring and little fingers are
held away from the object by IK, their joint values come back with the grasp, and they are
collision-checked (checked here against the object mesh with trimesh's signed distance)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from unigrasp.clouds.objects.instances import object_instance
from unigrasp.grasp.baseline import plan_baseline
from unigrasp.grasp.ik import _exp_so3, solve_ik
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.catalog import catalog, catalog_bundle, load_catalog_hand

TIPS = ("robot0:thdistal", "robot0:ffdistal", "robot0:mfdistal")


@pytest.fixture(scope="module")
def shadow3() -> Hand:
    entry = catalog()["shadow"]
    return load_hand(catalog_bundle("shadow"), dataclasses.replace(entry.options, fingers=TIPS,
                                                                   finger_names=("thumb", "index", "middle")))


def _free_links(hand: Hand) -> list[str]:
    """Links moved by a free joint (the fingers not named)."""
    out = []
    for name in hand.link_meshes:
        j = hand.tree.link_joint[hand.tree.link_index(name)]
        if j >= 0 and (np.abs(hand.tree.A[hand.tree.ancestors(int(j))][:, hand.free_joints]).sum() > 0):
            out.append(name)
    return out


def test_free_joints_are_the_fingers_not_named(shadow3: Hand) -> None:
    free = {n for n, f in zip(shadow3.tree.independent, shadow3.free_joints, strict=True) if f}
    assert free and all(n.startswith(("robot0:RF", "robot0:LF")) for n in free), free
    assert all(n.startswith(("robot0:rf", "robot0:lf")) for n in _free_links(shadow3))
    assert np.all(shadow3.held_away >= shadow3.lower) and np.all(shadow3.held_away <= shadow3.upper)
    for name in ("panda-hand", "allegro-3f", "shadow", "shadow-3f"):
        assert not load_catalog_hand(name).free_joints.any(), name  # every movable finger touches


def test_held_away_fingers_are_farther_from_the_grasp_than_at_the_centre(shadow3: Hand) -> None:
    centre = shadow3.tip_frames(shadow3.central)[0][0].mean(0)
    links = [shadow3.tree.link_index(n) for n in _free_links(shadow3)]
    _, p = shadow3.link_poses(np.stack([shadow3.central, shadow3.held_away]))
    at_centre, held = np.linalg.norm(p[:, links] - centre, axis=2).mean(1)
    assert held > at_centre


def test_ik_holds_them(shadow3: Hand) -> None:
    rng = np.random.default_rng(0)
    B = 64
    x = rng.uniform(shadow3.lower, shadow3.upper, (B, shadow3.dof))
    x[:, shadow3.free_joints] = shadow3.held_away[shadow3.free_joints]
    p, n = shadow3.tip_frames(x)
    R = _exp_so3(rng.normal(size=(B, 3)) * 2)
    t = rng.normal(size=(B, 3)) * 0.1
    res = solve_ik(shadow3, np.einsum("bij,bkj->bki", R, p) + t[:, None], -np.einsum("bij,bkj->bki", R, n))
    assert res.success.mean() >= 0.99
    free = shadow3.free_joints
    np.testing.assert_array_equal(res.x[:, free], np.broadcast_to(shadow3.held_away[free], (B, free.sum())))


def test_grasps_leave_the_other_fingers_clear_of_the_object(shadow3: Hand) -> None:
    inst = object_instance("proc_box_0000", 0)
    cloud = inst.cloud()
    res = plan_baseline(shadow3, cloud.points, cloud.normals, top_k=3, timeout_s=20.0)
    assert res.grasps, res.stats
    free = _free_links(shadow3)
    for g in res.grasps:
        assert g.x is not None and g.R is not None and g.t is not None
        joints = shadow3.joint_positions(g.x)
        held = shadow3.joint_positions(shadow3.held_away)
        for name, free_joint in zip(shadow3.tree.independent, shadow3.free_joints, strict=True):
            if free_joint:
                assert joints[name] == held[name]  # returned, and where they were held
        posed = shadow3.meshes_at(g.x)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = g.R, g.t
        pts = np.vstack([trimesh.sample.sample_surface(posed[n].copy().apply_transform(T), 300, seed=0)[0]
                         for n in free])
        depth = trimesh.proximity.signed_distance(inst.mesh, pts)  # > 0 inside the object
        assert depth.max() < 1e-3, f"a free finger is {depth.max() * 1e3:.1f} mm inside the object"

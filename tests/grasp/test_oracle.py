"""The validity oracle on a sphere and a box, with a 2- and a 3-finger hand, and on a box too low for a
gripper's pad centres: the grasps it accepts are grasps a person would accept (closure, the touching pad
points on the contacts, nothing through the object or the table)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from unigrasp.constants import CONTACT_TOL_M, NORMAL_TOL_DEG
from unigrasp.grasp.collision import CONTACT_REGION_M, LINK_TOL_M, TIP_TOL_M, distal_links
from unigrasp.grasp.ik import pad_variant
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.hands.sources.catalog import load_catalog_hand

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def _object(kind: str) -> tuple[trimesh.Trimesh, Cloud]:
    mesh = {"sphere": lambda: trimesh.creation.icosphere(subdivisions=4, radius=0.03),
            "box": lambda: trimesh.creation.box(extents=(0.05, 0.05, 0.05)),
            "low box": lambda: trimesh.creation.box(extents=(0.05, 0.05, 0.016))}[kind]()
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])  # resting on the table
    pts, face = trimesh.sample.sample_surface_even(mesh, 2048, seed=0)
    return mesh, Cloud(np.asarray(pts), mesh.face_normals[face])


def _candidates(cloud: Cloud, k: int, n: int, seed: int) -> np.ndarray:
    """Random contact sets, biased to opposing normals so that many are in force closure."""
    rng = np.random.default_rng(seed)
    first = rng.integers(0, len(cloud.points), n)
    cols = [first]
    for _ in range(k - 1):
        # Prefer points whose normal points away from the first one's.
        score = -cloud.normals @ cloud.normals[first].T + rng.random((len(cloud.points), n))
        cols.append(np.argmax(score, axis=0) if k == 2 else rng.integers(0, len(cloud.points), n))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize(("hand_name", "kind"), [("panda-hand", "sphere"), ("panda-hand", "box"),
                                                 ("allegro-3f", "sphere"), ("allegro-3f", "box"),
                                                 ("sawyer-gripper", "low box")])
def test_accepted_grasps_are_sound(hand_name: str, kind: str) -> None:
    hand = load_catalog_hand(hand_name)
    mesh, cloud = _object(kind)
    sets = _candidates(cloud, hand.n_fingers, 400, seed=1)
    v = validate(hand, cloud, sets, support_plane=TABLE)
    assert v.valid.sum() >= 5, f"only {v.valid.sum()} valid of {len(sets)} ({v.force_closure.sum()} in closure)"
    assert np.all(v.force_closure[v.valid] & v.ik_success[v.valid] & v.collision_free[v.valid])
    distal = distal_links(hand)
    pads = [int(v.solution(int(b))[5]) for b in np.flatnonzero(v.valid)]  # type: ignore[index]
    if kind == "low box":  # 16 mm high: the Sawyer's pad centres are 17 mm above its fingertips' ends
        assert all(pads), "a pad centre touched a contact on the low box without entering the table"
    for b in np.flatnonzero(v.valid)[:8]:
        sol = v.solution(int(b))
        assert sol is not None
        R, t, x, assign, residual, pad = sol
        # The touching points, from the link poses and the pad offsets (not from hand.tip_frames).
        Rl, pl = hand.tree.link_poses(x[None], hand.tip_links)
        touching = pad_variant(hand, pad)  # its pad points and normals: centres, distal or rolled
        p = np.einsum("kij,kj->ki", Rl[0], touching.tip_offsets) + pl[0]
        n = np.einsum("kij,kj->ki", Rl[0], touching.tip_normals)
        pw, nw = p @ R.T + t, n @ R.T
        c, m = cloud.points[sets[b][assign]], cloud.normals[sets[b][assign]]
        assert np.all(np.linalg.norm(pw - c, axis=1) < CONTACT_TOL_M) and residual < CONTACT_TOL_M
        assert np.all(np.einsum("ki,ki->k", nw, -m) > np.cos(np.radians(NORMAL_TOL_DEG)))
        # Nothing of the hand is inside the object (beyond LINK_TOL_M; TIP_TOL_M only near a contact,
        # for that finger's distal phalanx) or under the table.
        for link, piece in hand.meshes_at(x).items():
            verts = piece.vertices @ R.T + t
            assert verts[:, 2].min() > -LINK_TOL_M - 1e-9, f"{link} under the table"
            samples = trimesh.sample.sample_surface(piece, 300, seed=0)[0] @ R.T + t
            depth = -trimesh.proximity.signed_distance(mesh, samples)  # > 0 outside
            tol = np.full(len(samples), LINK_TOL_M)
            if link in distal:
                tol[np.linalg.norm(samples - c[distal[link]], axis=1) < CONTACT_REGION_M] = TIP_TOL_M
            worst = np.argmin(depth + tol)
            assert depth[worst] > -tol[worst] - 1e-3, f"{link} {(-depth[worst]) * 1e3:.1f} mm inside the {kind}"


def test_same_face_pairs_are_never_valid() -> None:
    hand = load_catalog_hand("panda-hand")
    _, cloud = _object("box")
    top = np.flatnonzero(cloud.normals[:, 2] > 0.99)
    sets = np.stack([top[:50], top[50:100]], axis=1)
    v = validate(hand, cloud, sets, support_plane=TABLE)
    assert not v.force_closure.any() and not v.valid.any()


def test_validate_checks_its_input() -> None:
    hand = load_catalog_hand("panda-hand")
    _, cloud = _object("sphere")
    with pytest.raises(ValueError, match="contact_sets"):
        validate(hand, cloud, np.zeros((3, 3), dtype=int))
    with pytest.raises(ValueError, match="indices"):
        validate(hand, cloud, np.array([[0, 5000]]))

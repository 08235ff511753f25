"""Hand-driven proposals: contact sets shaped like the hand's tip triangles, which the oracle accepts
more often than the paper's random force-closure candidates for hands with few joints."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from unigrasp.grasp.force_closure import force_closure
from unigrasp.grasp.heuristics import enumerate_candidates
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.grasp.proposals import COS_TOL, DIST_TOL_M, _edge_cosines, hand_shapes, propose
from unigrasp.hands.sources.catalog import load_catalog_hand

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


@pytest.fixture(scope="module")
def cloud() -> Cloud:
    mesh = trimesh.creation.box(extents=(0.05, 0.06, 0.09))
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])
    pts, face = trimesh.sample.sample_surface_even(mesh, 2048, seed=0)
    return Cloud(np.asarray(pts), mesh.face_normals[face])


@pytest.mark.parametrize("name", ["panda-hand", "jaco-3f"])
def test_proposals_match_a_tip_shape_of_the_hand(name: str, cloud: Cloud) -> None:
    hand = load_catalog_hand(name)
    sets = propose(hand, cloud.points, cloud.normals, max_sets=300)
    assert len(sets) > 50 and sets.shape[1] == hand.n_fingers
    assert len(np.unique(sets, axis=0)) == len(sets)
    D, E = _edge_cosines(cloud.points[sets], -cloud.normals[sets])  # (M, k, k)
    Dh, Eh = hand_shapes(hand)
    fits = (np.abs(D[:, None] - Dh[None]) < DIST_TOL_M + 1e-9).all(axis=(2, 3)) & (
        np.abs(E[:, None] - Eh[None]) < COS_TOL + 1e-9).all(axis=(2, 3))
    # Every side and every normal-edge cosine of a set agree with one configuration of the hand.
    assert fits.any(axis=1).all()


def test_proposals_are_valid_more_often_than_random_candidates(cloud: Cloud) -> None:
    hand = load_catalog_hand("jaco-3f")
    prop = propose(hand, cloud.points, cloud.normals, max_sets=400)
    rand = enumerate_candidates(cloud.points, cloud.normals, 3, max_candidates=4000, seed=0)
    rates = []
    for sets in (prop, rand):
        fc, _ = force_closure(cloud.points[sets], cloud.normals[sets], centroid=cloud.centroid, radius=cloud.radius)
        v = validate(hand, cloud, sets[fc][:96], support_plane=TABLE)
        rates.append(v.ik_success.mean())
    # Measured 0.15 vs 0.0 since the pad rule counts the tip's own pad boxes (jaco's pinky pad moved onto
    # its pad box, at a corner): was over 0.2 before. The claim is the gap, not its size.
    assert rates[0] > rates[1] + 0.1, rates


def test_only_two_and_three_fingers(cloud: Cloud) -> None:
    with pytest.raises(ValueError, match="2 and 3 fingers"):
        propose(load_catalog_hand("allegro"), cloud.points, cloud.normals)

"""Collision: a hand placed through an object is caught; one clear of it is not."""

from __future__ import annotations

import numpy as np
import trimesh

from unigrasp.grasp.collision import hand_collides
from unigrasp.hands.catalog import load_catalog_hand


def _box_cloud(centre: np.ndarray, extents: tuple[float, float, float], n: int = 2000) -> np.ndarray:
    box = trimesh.creation.box(extents=extents)
    pts, _ = trimesh.sample.sample_surface(box, n, seed=0)
    return np.asarray(pts) + centre


def test_object_through_the_palm_collides_and_clear_one_does_not() -> None:
    hand = load_catalog_hand("robotiq-3f")
    R = np.eye(3)[None].repeat(2, 0)
    x = hand.central[None].repeat(2, 0)
    palm = hand.meshes_at(hand.central)[hand.palm_link]
    centre = palm.bounds.mean(0)
    through = _box_cloud(centre, (0.3, 0.02, 0.02))  # a bar through the palm
    t = np.array([[0, 0, 0], [0, 0, 2.0]])  # second: the hand 2 m away
    hit = hand_collides(hand, R, t, x, through)
    assert hit.tolist() == [True, False]


def test_grasp_of_a_small_box_between_open_jaws_is_free_and_closed_jaws_are_not() -> None:
    hand = load_catalog_hand("panda-hand")
    p_open, _ = hand.tip_frames(hand.upper)  # jaws 8 cm apart
    mid = p_open[0].mean(0)
    cloud = _box_cloud(mid, (0.03, 0.03, 0.03))
    R = np.eye(3)[None].repeat(2, 0)
    t = np.zeros((2, 3))
    x = np.stack([hand.upper, hand.lower])  # open, then closed through the box
    assert hand_collides(hand, R, t, x, cloud).tolist() == [False, True]


def test_support_plane() -> None:
    hand = load_catalog_hand("panda-hand")
    R = np.eye(3)[None].repeat(2, 0)
    x = hand.central[None].repeat(2, 0)
    t = np.array([[0, 0, 0.5], [0, 0, 0.0]])
    lowest = min(m.bounds[0, 2] for m in hand.meshes_at(hand.central).values())
    plane = (np.array([0.0, 0.0, 1.0]), 0.5 + lowest - 0.01)  # just below the first pose's lowest point
    far = np.array([[10.0, 10.0, 10.0]])
    assert hand_collides(hand, R, t, x, far, plane).tolist() == [False, True]

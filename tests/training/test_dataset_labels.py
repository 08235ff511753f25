"""The label kernels and the tip-distance filter, on small fixtures made in code."""

from __future__ import annotations

import numpy as np
import pytest

from training.data.hands import load_dataset_hand, tip_distance_filter, tip_distance_ranges
from training.data.labels import relaxed_match, relaxed_witness, spread_sample, stage_labels, sub_sets
from unigrasp.constants import CONTACT_TOL_M


def test_relaxed_match_tolerance_and_order():
    rng = np.random.default_rng(0)
    V = rng.uniform(-0.1, 0.1, size=(5, 3, 3))
    near = V[[2]] + 0.9 * CONTACT_TOL_M / np.sqrt(3)  # every point 4.5 mm away
    far = V[[2]].copy()
    far[0, 1] += [0.0, 0.0, 1.1 * CONTACT_TOL_M]  # one point 5.5 mm away
    shuffled = near[:, [2, 0, 1]]  # a set has no order
    got = relaxed_match(np.concatenate([near, far, shuffled]), V)
    assert got.tolist() == [True, False, True]
    assert not relaxed_match(near, V[:0]).any()
    # the witness is the stored set that matched (the nearest one), -1 where none is within the tolerance
    assert relaxed_witness(np.concatenate([near, far, shuffled]), V).tolist() == [2, -1, 2]
    with pytest.raises(ValueError):
        relaxed_match(near[:, :2], V)


def test_spread_sample_is_spread_and_capped():
    # two tight clusters of 50 sets: a sample of 2 takes one from each
    rng = np.random.default_rng(1)
    P = np.concatenate([rng.normal(0, 1e-3, (50, 2, 3)), rng.normal(1, 1e-3, (50, 2, 3))])
    idx = spread_sample(P, 2)
    assert len(idx) == 2 and (idx[0] < 50) != (idx[1] < 50)
    assert spread_sample(P, 500).tolist() == list(range(100))


def test_stage_labels_from_triplets():
    pos = np.array([[0, 3, 7], [3, 7, 9]])
    s = stage_labels(pos, 12)
    assert np.flatnonzero(s["stage1_points"]).tolist() == [0, 3, 7, 9]
    assert s["stage2_pairs"].tolist() == [[0, 3], [0, 7], [3, 7], [3, 9], [7, 9]]
    assert s["stage3_triplets"].tolist() == pos.tolist()
    two = stage_labels(np.array([[5, 1]]), 8)
    assert two["stage2_pairs"].tolist() == [[1, 5]] and "stage3_triplets" not in two
    assert stage_labels(np.zeros((0, 3), int), 8)["stage1_points"].sum() == 0


def test_sub_sets_are_every_later_stage_positive_of_many_finger_sets():
    """A 5-finger hand's stage-n positives (n = 3, 4) are the valid sets' n-member sub-sets, sorted and unique;
    at n = 3 they equal the triplet labels of stage_labels for 3-finger sets."""
    pos = np.array([[9, 1, 4, 7, 2], [1, 2, 4, 7, 11]])
    four = sub_sets(pos, 4)
    assert four.shape == (9, 4)  # 5 + 5 sub-sets, {1, 2, 4, 7} in both
    assert [1, 2, 4, 7] in four.tolist() and (np.diff(four, axis=1) > 0).all()
    assert len(np.unique(four, axis=0)) == len(four)
    assert sub_sets(pos, 5).tolist() == [[1, 2, 4, 7, 9], [1, 2, 4, 7, 11]]
    tri = np.array([[0, 3, 7], [3, 7, 9]])
    assert sub_sets(tri, 3).tolist() == stage_labels(tri, 12)["stage3_triplets"].tolist()
    assert sub_sets(tri, 2).tolist() == stage_labels(tri, 12)["stage2_pairs"].tolist()
    assert sub_sets(np.zeros((0, 5), int), 3).shape == (0, 3)


def test_tip_distance_filter_keeps_reachable_and_drops_too_wide():
    hand = load_dataset_hand("proc_00000")
    ranges = tip_distance_ranges(hand, n=500, margin=0.0)
    k = hand.n_fingers
    rng = np.random.default_rng(2)
    p, _ = hand.tip_frames(rng.uniform(hand.lower, hand.upper, size=(200, hand.dof)))
    ok = tip_distance_filter(ranges, p)
    assert ok.mean() > 0.95  # sampled like the ranges: nearly all inside
    wide = p.copy()
    wide[:, 0] += (ranges[..., 1].max() + 0.05) * np.eye(3)[0]  # tip 0 far beyond the widest span
    assert not tip_distance_filter(ranges, wide).any()
    assert ranges.shape == (k, k, 2) and (ranges[..., 0] <= ranges[..., 1]).all()

"""The baseline draws candidates from the hand's own tip shapes (unigrasp.grasp.proposals) as well as from the
object heuristics, for 2 to 5 fingers: merged, deduplicated, force-closure filtered, interleaved."""

from __future__ import annotations

import time

import numpy as np
import pytest
from boxes import box_on_table

from unigrasp.grasp.baseline import _interleave, baseline_proposals, merge_candidates, rank_baseline
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.verify import closure_of, verify_ranked
from unigrasp.hands.sources.catalog import load_catalog_hand


@pytest.fixture(scope="module")
def box() -> Cloud:
    return Cloud(*box_on_table((0.05, 0.04, 0.08)))


def test_merge_keeps_proposals_first_in_finger_order_and_drops_duplicates() -> None:
    prop = np.array([[5, 1, 3], [7, 8, 9], [1, 3, 5]])  # the third is the first's points again
    heur = np.array([[1, 3, 5], [2, 4, 6], [2, 4, 6], [7, 8, 9]])
    sets, from_hand = merge_candidates(prop, heur)
    assert sets.tolist() == [[5, 1, 3], [7, 8, 9], [2, 4, 6]]
    assert from_hand.tolist() == [True, True, False]
    assert _interleave(np.array([10, 11, 12]), np.array([20])).tolist() == [10, 20, 11, 12]


def _reached(hand, cloud: Cloud, proposals: bool, n: int = 128) -> tuple[int, int, np.ndarray]:
    """(IK solved, valid) among the first n ranked sets (all checked: no time limit), and the ranked sets."""
    r = rank_baseline(hand, cloud, max_candidates=2000, proposals=proposals)
    done = verify_ranked(hand, cloud, r.sets[:n], r.scores[:n], top_k=n, deadline=time.perf_counter() + 600,
                         closure=(r.fc[:n], r.quality[:n]))
    return done.stats.ik_solved, done.stats.collision_free, r.sets


def test_robotiq_3f_reaches_its_proposals_not_the_heuristic_sets(box: Cloud) -> None:
    """The Robotiq 3-finger (4 joints) reaches none of the heuristic triplets on this box (no table); with its
    proposals interleaved IK solves many of the first 128. Measured 2026-12-17: heuristics 0 solved; with
    proposals 96 solved of 640 checked and 3 valid grasps, then 67 of 896 and 0 valid while the pad rule
    of unigrasp/hands was being changed (collisions are the hands layer's question, reach is this one's)."""
    hand = load_catalog_hand("robotiq-3f")
    solved_heur, _, _ = _reached(hand, box, proposals=False)
    solved_prop, _, sets = _reached(hand, box, proposals=True)
    assert solved_heur == 0 and solved_prop >= 10, (solved_heur, solved_prop)
    prop = baseline_proposals(hand, box, 1000)  # the baseline's: half of max_candidates
    assert tuple(sets[0]) in {tuple(s) for s in prop}  # the ranking leads with the hand's best proposal


@pytest.mark.parametrize("name", ["allegro", "shadow"])
def test_many_finger_rankings_put_the_hands_sets_first(name: str, box: Cloud) -> None:
    """4 and 5 fingers: the ranking holds every hand-driven set in force closure (proposals and closing
    sweeps), all of them before the drawn sets (of which the IK solves almost none)."""
    hand = load_catalog_hand(name)
    r = rank_baseline(hand, box, max_candidates=300)
    prop = baseline_proposals(hand, box, 150)  # the baseline's: half of max_candidates
    fc, _ = closure_of(box, np.unique(np.sort(prop, axis=1), axis=0))
    from_hand = np.array([tuple(s) in {tuple(p) for p in prop} for s in r.sets], dtype=bool)
    assert r.sets.shape[1] == hand.n_fingers and r.fc.all() and (~from_hand).any()
    assert (np.diff(r.scores) <= 0).all() and (r.scores <= r.quality).all()  # a ranker's scores fall with rank
    assert from_hand.sum() == fc.sum() > 0  # every hand-driven set in force closure, none other
    assert from_hand[: fc.sum()].all()  # the hand's sets first
    hand_only = rank_baseline(hand, box, max_candidates=300, heuristics=False)
    assert len(hand_only.sets) == fc.sum()


def test_batch_sizes_cover_the_list_from_the_first_batch_doubling() -> None:
    from unigrasp.grasp.verify import batch_sizes, first_batch_for

    assert batch_sizes(150) == [64, 64, 22]
    assert batch_sizes(150, first=20) == [20, 40, 64, 26]
    assert batch_sizes(5, first=20) == [5] and batch_sizes(0, first=20) == []
    assert first_batch_for(10) == 20 and first_batch_for(1) == 8


def test_the_first_batch_changes_the_work_not_the_grasps(box: Cloud) -> None:
    """Verification in rank order: whatever the batch sizes, the same first valid sets come back."""
    hand = load_catalog_hand("panda-hand")
    r = rank_baseline(hand, box, max_candidates=2000)
    found = []
    for first in (None, 4):
        done = verify_ranked(hand, box, r.sets[:200], r.scores[:200], top_k=3, deadline=time.perf_counter() + 600,
                             closure=(r.fc[:200], r.quality[:200]), first_batch=first)
        found.append((done.order, done.evaluated))
    assert len(found[0][0]) == 3 and found[0][0] == found[1][0]
    assert found[1][1] <= found[0][1]

"""Shape fit (unigrasp.grasp.reach): contact sets whose shape the hand's fingertips can take, checked against
the hand's own tip frames and against the IK (an independent reference: it solves from the kinematics)."""

from __future__ import annotations

import numpy as np
import pytest
from boxes import box_on_table
from scipy.spatial.transform import Rotation

from unigrasp.grasp.baseline import rank_baseline
from unigrasp.grasp.ik import solve_ik
from unigrasp.grasp.oracle import Cloud
from unigrasp.grasp.proposals import out_of_plane
from unigrasp.grasp.reach import DROP_COVERAGE, coverage, fit_distance, fits, in_shape_order, shape_index, shape_order
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.sources.catalog import load_catalog_hand


@pytest.fixture(scope="module")
def jaco() -> Hand:
    return load_catalog_hand("jaco-3f")


def test_the_hands_own_tip_shapes_fit_in_any_pose_and_order_and_a_far_wider_one_does_not(jaco: Hand) -> None:
    rng = np.random.default_rng(3)
    X = rng.uniform(jaco.lower, jaco.upper, (20, jaco.dof))  # configurations the index did not sample
    p, pad = jaco.tip_frames(X)  # (20, 3, 3) root frame
    R = Rotation.random(20, random_state=4).as_matrix()
    t = rng.normal(size=(20, 1, 3))
    pw, nw = np.einsum("bij,bkj->bki", R, p) + t, np.einsum("bij,bkj->bki", R, pad)
    points, normals = pw.reshape(-1, 3), -nw.reshape(-1, 3)  # a pad presses against the outward normal
    sets = np.arange(60).reshape(20, 3)
    assert fits(jaco, points, normals, sets).mean() >= 0.95
    assert fits(jaco, points, normals, sets[:, [2, 0, 1]]).mean() >= 0.95  # another order the IK tries
    assert fits(jaco, points, normals, sets[:, [1, 0, 2]]).mean() >= 0.95  # a reversed one
    wide = (pw - pw.mean(1, keepdims=True)) * 5 + pw.mean(1, keepdims=True)  # the same shape five times larger
    assert not fits(jaco, wide.reshape(-1, 3), normals, sets).any()
    flipped = fits(jaco, points, -normals, sets)  # pads facing away from the surfaces
    assert flipped.mean() <= 0.2


def test_pads_mirrored_about_the_contacts_plane_do_not_fit(jaco: Hand) -> None:
    """The same sides and pad-edge cosines with every normal's out-of-plane component negated: a shape the
    cosines alone cannot tell from the hand's own (without the out-of-plane components all of them fit). The
    Jaco is nearly mirror-symmetric, so it takes some mirrored shapes with two fingers swapped; most others
    now do not fit."""
    rng = np.random.default_rng(5)
    p, pad = jaco.tip_frames(rng.uniform(jaco.lower, jaco.upper, (200, jaco.dof)))
    u = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    o = out_of_plane(p, pad)
    tilted = np.abs(o).max(axis=1) > 0.4  # mirroring moves a component by twice itself: past the tolerance
    assert tilted.sum() >= 50
    mirrored = pad - 2 * o[..., None] * u[:, None]
    np.testing.assert_allclose(out_of_plane(p, mirrored), -o, atol=1e-9)
    sets = np.arange(600).reshape(200, 3)
    points = p.reshape(-1, 3)
    assert fits(jaco, points, -pad.reshape(-1, 3), sets).mean() >= 0.95
    assert fits(jaco, points, -mirrored.reshape(-1, 3), sets)[tilted].mean() <= 0.75


def test_sets_the_ik_solves_fit_and_most_it_cannot_do_not(jaco: Hand) -> None:
    """On a box, every set the IK puts the Jaco's pads on fits one of its sampled shapes; of the sets it cannot
    solve, most do not fit (the test says something)."""
    box = Cloud(*box_on_table((0.05, 0.04, 0.06)))
    sets = rank_baseline(jaco, box, max_candidates=1000).sets[:300]
    f = fits(jaco, box.points, box.normals, sets)
    solved = solve_ik(jaco, box.points[sets], box.normals[sets], seed=0).success
    assert solved.sum() >= 30 and (~solved).sum() >= 30
    assert f[solved].mean() >= 0.98
    assert (~f[~solved]).mean() >= 0.7


def test_shape_order_puts_close_fits_first_and_misfits_last(jaco: Hand) -> None:
    """A covered hand (the Jaco): the fitting sets by rank fraction + fit distance, then the others in rank order."""
    box = Cloud(*box_on_table((0.05, 0.04, 0.06)))
    sets = rank_baseline(jaco, box, max_candidates=500).sets[:100]
    d = fit_distance(jaco, box.points, box.normals, sets)
    f = np.isfinite(d)
    assert 0 < f.sum() < len(f) and np.all((d[f] >= 0) & (d[f] < 1))
    order = shape_order(jaco, box.points, box.normals, sets)
    assert sorted(order.tolist()) == list(range(len(sets)))
    assert np.array_equal(f[order], np.sort(f)[::-1])  # the fitting ones first
    key = order[: f.sum()] / len(sets) + d[order[: f.sum()]]
    assert np.all(np.diff(key) >= 0) and np.all(np.diff(order[f.sum():]) > 0)
    assert not np.all(np.diff(order[: f.sum()]) > 0)  # the distances reorder the fits: the test says something
    np.testing.assert_array_equal(shape_order(jaco, box.points, box.normals, sets, drop=True), order[: f.sum()])


def test_the_hands_own_shapes_are_close_fits_and_perturbed_ones_farther(jaco: Hand) -> None:
    rng = np.random.default_rng(6)
    p, pad = jaco.tip_frames(rng.uniform(jaco.lower, jaco.upper, (50, jaco.dof)))
    sets = np.arange(150).reshape(50, 3)
    own = fit_distance(jaco, p.reshape(-1, 3), -pad.reshape(-1, 3), sets)
    moved = p + rng.normal(scale=0.003, size=p.shape)  # 3 mm off per contact
    off = fit_distance(jaco, moved.reshape(-1, 3), -pad.reshape(-1, 3), sets)
    assert np.median(own) < 0.15 and np.median(off[np.isfinite(off)]) > 2 * np.median(own)


def test_hands_not_served_fit_everything() -> None:
    panda = load_catalog_hand("panda-hand")
    assert shape_index(panda) is None
    box = Cloud(*box_on_table((0.05, 0.04, 0.06)))
    assert fits(panda, box.points, box.normals, np.array([[0, 1], [2, 3]])).all()


def test_the_network_ranker_puts_the_fitting_sets_first(jaco: Hand) -> None:
    """PSSNRanker with shape_order: the network's sets in shape order (the fitting ones first), scores
    non-increasing; without it, the network's order (a stand-in network returns a fixed list)."""
    from unigrasp.inference.hands import PreparedHand
    from unigrasp.inference.pssn import PSSNRanker

    box = Cloud(*box_on_table((0.05, 0.04, 0.06)))
    listed = rank_baseline(jaco, box, max_candidates=500).sets[:100]
    listed = listed[np.random.default_rng(0).permutation(len(listed))]
    scores = np.linspace(1.0, 0.0, len(listed))

    class Listed:
        def run(self, points: np.ndarray, hand: np.ndarray, normals: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, None]:
            return listed, scores, None  # a graph without point scores

    prepared = PreparedHand(jaco, jaco.configurations(), np.zeros((1, 1, 3), np.float32), np.zeros(768, np.float32))
    f = fits(jaco, box.points, box.normals, listed)
    assert 0 < f.sum() < len(f)
    kept = PSSNRanker({3: Listed()}, drop_misfits=False, version="test").rank(prepared, box, seed=0)  # type: ignore[dict-item]
    assert np.array_equal(kept.sets, listed[shape_order(jaco, box.points, box.normals, listed)])
    assert set(map(tuple, kept.sets[: f.sum()])) == set(map(tuple, listed[f]))
    assert np.all(np.diff(kept.scores) <= 0) and kept.source == "pssn"
    # the Jaco's shapes are covered (a fresh configuration fits), so by default the misfits are left out
    assert coverage(jaco) >= DROP_COVERAGE
    r = PSSNRanker({3: Listed()}, version="test").rank(prepared, box, seed=0)  # type: ignore[dict-item]
    assert np.array_equal(r.sets, kept.sets[: f.sum()]) and np.array_equal(r.scores, kept.scores[: f.sum()])
    plain = PSSNRanker({3: Listed()}, shape_order=False, version="test").rank(prepared, box, seed=0)  # type: ignore[dict-item]
    assert np.array_equal(plain.sets, listed) and np.array_equal(plain.scores, scores)


def test_misfits_are_dropped_only_where_the_index_covers_the_hand() -> None:
    """allegro-3f (12 joints) has shapes the samples miss (coverage about 0.75): its misfits stay, after the fits."""
    from unigrasp.grasp.baseline import Ranking

    allegro = load_catalog_hand("allegro-3f")
    assert 0.5 < coverage(allegro) < DROP_COVERAGE
    box = Cloud(*box_on_table((0.05, 0.04, 0.06)))
    r = rank_baseline(allegro, box, max_candidates=500)
    out = in_shape_order(allegro, box, r, 100, drop=True)
    assert len(out.sets) == len(r.sets) and np.array_equal(out.sets[100:], r.sets[100:])
    assert isinstance(out, Ranking) and np.all(np.diff(out.scores) <= 0)

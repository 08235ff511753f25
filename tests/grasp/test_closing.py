"""Closing sweeps (unigrasp.grasp.closing): contact sets where the hand, closing finger by finger, touches the
object -- for 3 to 5 fingers."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from boxes import box_on_table

from training.data.hands import load_dataset_hand
from unigrasp.grasp.baseline import (
    LATER_SHARE,
    SWEEP_PATIENCE,
    LaterRankings,
    Ranking,
    plan_baseline,
    rank_baseline,
    rank_sweeps,
)
from unigrasp.grasp.closing import _rotations, closing_sets, sweep_plan
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.grasp.proposals import SHARED, propose
from unigrasp.grasp.verify import closure_of
from unigrasp.hands.sources.catalog import load_catalog_hand

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


@pytest.fixture(scope="module")
def box() -> Cloud:
    return Cloud(*box_on_table((0.05, 0.04, 0.08)))


def test_the_sweep_serves_fingers_on_joints_of_their_own() -> None:
    shadow = load_catalog_hand("shadow")
    plan = sweep_plan(shadow)
    assert plan is not None
    assert set(plan["owner"][plan["owner"] >= 0].tolist()) == set(range(shadow.n_fingers))  # every finger moves
    for key in ("open", "closed"):
        assert (plan[key] >= shadow.lower - 1e-12).all() and (plan[key] <= shadow.upper + 1e-12).all()
    # closing brings the tips together: their spread about the centroid shrinks from open to closed
    x_open = np.where(plan["spread"], shadow.central, plan["open"])
    x_closed = np.where(plan["spread"], shadow.central, plan["closed"])
    p_open, _ = shadow.tip_frames(x_open)
    p_closed, _ = shadow.tip_frames(x_closed)
    spread = [np.linalg.norm(p[0] - p[0].mean(0), axis=1).mean() for p in (p_open, p_closed)]
    assert spread[1] < spread[0]
    robotiq = sweep_plan(load_catalog_hand("robotiq-3f"))  # two fingers share the scissor joint: held still
    assert robotiq is not None and not robotiq["together"]
    assert robotiq["spread"][robotiq["owner"] == SHARED].all()
    assert sweep_plan(load_catalog_hand("panda-hand")) is None  # two fingers


def test_one_actuator_closes_every_finger_at_once() -> None:
    """A procedural 3-finger gripper with one slide joint for all fingers, 120 degrees apart (proc_00026,
    stream 0): the sweep closes them together, and a set needs all three touching within TOGETHER_STEPS
    steps. On a cylinder some are valid (measured 2026-12-18: 15 of the first 64 in force closure; a box's
    faces meet no radial pads at 120 degrees, and neither the sweep nor the proposals find one there)."""
    mesh = trimesh.creation.cylinder(radius=0.025, height=0.08, sections=64)
    mesh.apply_translation([0.0, 0.0, 0.04])
    pts, face = trimesh.sample.sample_surface_even(mesh, 2048, seed=0)
    cylinder = Cloud(np.asarray(pts), mesh.face_normals[face])
    hand = load_dataset_hand("proc_00026")
    plan = sweep_plan(hand)
    assert hand.n_fingers == 3 and hand.dof == 1
    assert plan is not None and plan["together"] and (plan["owner"] == SHARED).all()
    swept = closing_sets(hand, cylinder.points, cylinder.normals, support_plane=TABLE)
    fc, _ = closure_of(cylinder, swept)
    assert validate(hand, cylinder, swept[fc][:64], support_plane=TABLE).valid.sum() >= 3


@pytest.mark.parametrize("name", ["allegro", "shadow"])
def test_closing_sets_are_valid_more_often_than_the_shape_proposals(name: str, box: Cloud) -> None:
    """Among the first 64 sets in force closure, the oracle (IK, collision, table) accepts more of the
    closing sweeps' than of the shape-matching proposals'. Measured 2026-12-18 on this box: allegro 18,
    shadow 9 of 64 (the proposals: 0-3 per held-out object for the Shadow)."""
    hand = load_catalog_hand(name)
    swept = closing_sets(hand, box.points, box.normals, support_plane=TABLE)
    prop = propose(hand, box.points, box.normals, support_plane=TABLE)
    assert swept.shape[1] == hand.n_fingers and len(swept)
    assert (np.diff(np.sort(swept, axis=1), axis=1) > 0).all()  # distinct points
    assert len(np.unique(np.sort(swept, axis=1), axis=0)) == len(swept)  # distinct sets

    def valid(sets: np.ndarray) -> int:
        fc, _ = closure_of(box, sets)
        return int(validate(hand, box, sets[fc][:64], support_plane=TABLE).valid.sum()) if fc.any() else 0

    assert valid(swept) >= 4 and valid(swept) > valid(prop), (valid(swept), valid(prop))


def test_closing_sets_keep_the_hand_above_the_table(box: Cloud) -> None:
    """With the table raised to 2 cm under the box's top, the hand can close on the top 2 cm only: far fewer
    sets, and every contact stays within reach above that plane."""
    hand = load_catalog_hand("allegro")
    low = closing_sets(hand, box.points, box.normals, support_plane=TABLE)
    plane = (np.array([0.0, 0.0, 1.0]), 0.06)  # z = 0.06
    high = closing_sets(hand, box.points, box.normals, support_plane=plane)
    assert len(high) < len(low) / 2
    assert (box.points[high][..., 2] > 0.06 - 0.01).all()


def test_five_fingers_plan_from_the_hands_sets_first(box: Cloud) -> None:
    """The 5-finger Shadow plans on the box from its hand-driven sets: a grasp without drawing sets."""
    hand = load_catalog_hand("shadow")
    res = plan_baseline(hand, box.points, box.normals, top_k=1, support_plane=TABLE, timeout_s=30.0)
    assert len(res.grasps) == 1
    assert res.stats.ik_solved >= 1 and res.stats.collision_free >= 1
    assert res.stats.candidates < 2000  # the drawn phase (20 000 sets) never ran


def test_more_sweeps_rank_only_new_sets_in_force_closure(box: Cloud) -> None:
    hand = load_catalog_hand("allegro")
    first = closing_sets(hand, box.points, box.normals, support_plane=TABLE)
    more = rank_sweeps(hand, Cloud(box.points, box.normals), seed=1, support_plane=TABLE, exclude=first)
    assert len(more.sets) > 0 and more.fc.all()
    assert np.all(np.diff(more.scores) <= 0)
    seen = {tuple(r) for r in np.sort(first, axis=1).tolist()}
    assert not any(tuple(r) in seen for r in np.sort(more.sets, axis=1).tolist())
    again = rank_sweeps(hand, Cloud(box.points, box.normals), seed=1, support_plane=TABLE)
    assert len(again.sets) >= len(more.sets)  # without exclude, the overlap with the first sweep stays


def test_later_rankings_sweep_while_they_find_then_draw(box: Cloud) -> None:
    """After the first ranking: sweeps with seeds 1, 2, ... while they find grasps; SWEEP_PATIENCE sweeps in
    a row without one end them, then the drawn sets come once, then nothing."""
    hand = load_catalog_hand("allegro")
    later = LaterRankings(hand, box, support_plane=TABLE, max_candidates=100)
    first = Ranking(np.zeros((0, 4), dtype=np.int64), np.zeros(0), np.zeros(0, dtype=bool), np.zeros(0), 0)
    r = later.next(first, 2)
    assert r is not None and later.drawn
    swept = closing_sets(hand, box.points, box.normals, seed=1, support_plane=TABLE)
    assert {tuple(x) for x in r.sets.tolist()} <= {tuple(x) for x in swept.tolist()}
    r = later.next(r, 1)  # it found one: the sweeps go on
    for _ in range(SWEEP_PATIENCE):
        assert r is not None and later.drawn and later.left()
        r = later.next(r, 0)
    assert r is not None and not later.drawn  # the drawn sets, ranked by quality
    assert len(r.sets) <= 100 and r.fc.all()
    assert later.next(r, 0) is None and not later.left()
    assert LaterRankings(load_catalog_hand("panda-hand"), box).next(first, 0) is None  # 2 fingers: none


def test_three_fingers_get_the_rest_of_the_heuristic_sets_once(box: Cloud) -> None:
    """A 3-finger hand's later ranking is the object's heuristic sets (max_candidates of them) less every set
    already ranked, by quality; then nothing."""

    hand = load_catalog_hand("allegro-3f")
    first = rank_baseline(hand, box, max_candidates=300, support_plane=TABLE)
    later = LaterRankings(hand, box, support_plane=TABLE, max_candidates=3000)
    assert later.left()
    r = later.next(first, 0)
    assert r is not None and len(r.sets) and r.fc.all() and not later.left()
    seen = {tuple(sorted(x)) for x in first.sets.tolist()}
    again = [tuple(sorted(x)) for x in r.sets.tolist()]
    assert not seen & set(again) and len(set(again)) == len(again)
    assert np.all(np.diff(r.scores) <= 0) and np.all(r.scores <= r.quality)
    everything = rank_baseline(hand, box, max_candidates=3000, support_plane=TABLE, proposals=False)
    assert len(r.sets) == len({tuple(sorted(x)) for x in everything.sets.tolist()} - seen)
    assert later.next(r, 0) is None


def test_a_later_ranking_that_would_end_past_the_deadline_is_not_begun(box: Cloud) -> None:
    """verify_rankings begins the next ranking only if the time left is at least what the last one took."""
    import time

    from unigrasp.grasp.baseline import verify_rankings

    hand = load_catalog_hand("allegro")
    empty = Ranking(np.zeros((0, 4), dtype=np.int64), np.zeros(0), np.zeros(0, dtype=bool), np.zeros(0), 0)
    calls = []

    untils: list[float | None] = []

    class Slow(LaterRankings):
        def next(self, last: Ranking, found: int, until: float | None = None) -> Ranking | None:
            calls.append(time.perf_counter())
            untils.append(until)
            time.sleep(0.3)
            return empty

    later = Slow(hand, box)
    t0 = time.perf_counter()
    done = verify_rankings(hand, box, empty, later, top_k=1, deadline=t0 + 0.75)
    assert len(calls) == 2  # at 0 s and 0.3 s; at 0.6 s another 0.3 s would end past the deadline
    assert done.stats.timed_out and not done.grasps
    for began, until in zip(calls, untils, strict=True):  # each may take half the time left, where it can stop
        assert until is not None and began - 0.05 <= until - LATER_SHARE * (t0 + 0.75 - began) <= began
    calls.clear()
    done = verify_rankings(hand, box, empty, Slow(hand, box), top_k=1, deadline=time.perf_counter() + 0.45)
    assert len(calls) == 1  # at 0 s (nothing measured yet); at 0.3 s, 0.3 s more would end past it
    assert done.stats.timed_out


def test_the_sweep_in_chunks_finds_what_one_sweep_finds_and_stops_at_its_deadline(
        box: Cloud, monkeypatch: pytest.MonkeyPatch) -> None:
    """The poses are drawn at once and swept a chunk at a time: the sets are the same for any chunk size (and a
    deadline far off changes nothing); with its deadline passed no chunk is begun."""
    import time

    import unigrasp.grasp.closing as closing

    hand = load_catalog_hand("allegro")
    chunked = closing_sets(hand, box.points, box.normals, seed=3, support_plane=TABLE)
    assert closing.CHUNK_POSES < closing.POSES and len(chunked)
    far = closing_sets(hand, box.points, box.normals, seed=3, support_plane=TABLE, deadline=time.perf_counter() + 600)
    monkeypatch.setattr(closing, "CHUNK_POSES", closing.POSES)
    whole = closing_sets(hand, box.points, box.normals, seed=3, support_plane=TABLE)
    assert np.array_equal(chunked, whole) and np.array_equal(far, whole)
    late = closing_sets(hand, box.points, box.normals, seed=3, support_plane=TABLE, deadline=time.perf_counter())
    assert late.shape == (0, 4)


def test_a_ranking_given_a_deadline_stops_at_it(box: Cloud, monkeypatch: pytest.MonkeyPatch) -> None:
    """With its deadline passed, the baseline's ranking of a 5-finger hand begins none of its proposal
    configurations and no closing sweep, and ranks nothing; without one it ranks the hand's sets."""
    import time

    import unigrasp.grasp.baseline as baseline

    hand = load_catalog_hand("shadow")
    assert len(rank_baseline(hand, box, max_candidates=500, support_plane=TABLE).sets)

    def never(*a: object, **kw: object) -> np.ndarray:
        raise AssertionError("a closing sweep begun past the deadline")

    monkeypatch.setattr(baseline, "closing_sets", never)
    late = rank_baseline(hand, box, max_candidates=500, support_plane=TABLE, deadline=time.perf_counter())
    assert len(late.sets) == 0 and late.enumerated == 0


def test_the_service_baseline_sweeps_again_for_five_fingers(box: Cloud) -> None:
    """The service's predictor gives the 5-finger baseline the same later sweeps: with a first ranking that
    holds no set it still returns grasps, scores falling with the rank, the sweeps' sets counted."""
    from unigrasp.inference.hands import PreparedHand, prepare_hand
    from unigrasp.inference.predictor import BaselineRanker, predict

    class Empty(BaselineRanker):
        def rank(self, prepared: PreparedHand, cloud: Cloud, *, seed: int,
                 support_plane: tuple[np.ndarray, float] | None = None, point_scores: np.ndarray | None = None,
                 deadline: float | None = None) -> Ranking:
            return Ranking(np.zeros((0, 5), dtype=np.int64), np.zeros(0), np.zeros(0, dtype=bool), np.zeros(0), 0)

    prepared = prepare_hand(load_catalog_hand("shadow"))
    pred = predict(prepared, box.points, box.normals, Empty(), top_k=3, timeout_s=60.0, support_plane=TABLE)
    assert len(pred.grasps) == 3
    scores = [g.score for g in pred.grasps]
    assert scores == sorted(scores, reverse=True)
    assert pred.stats.candidates > 0 and pred.stats.collision_free >= 3


def test_the_service_baselines_first_ranking_may_take_half_the_budget(box: Cloud,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """predict gives the baseline's first ranking a stop at LATER_SHARE of the time left (the rest verifies what
    it ranked); without IK there is nothing to leave time for, and it gets none."""
    import time

    import unigrasp.inference.predictor as predictor
    from unigrasp.inference.hands import prepare_hand

    stops: list[float | None] = []
    ranked = predictor.rank_baseline

    def spy(*a: object, deadline: float | None = None, **kw: object) -> Ranking:
        stops.append(deadline)
        return ranked(*a, deadline=deadline, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(predictor, "rank_baseline", spy)
    prepared = prepare_hand(load_catalog_hand("allegro-3f"))
    t0 = time.perf_counter()
    predictor.predict(prepared, box.points, box.normals, predictor.BaselineRanker(), top_k=1, timeout_s=8.0,
                      support_plane=TABLE, started=t0)
    stop = stops[-1]
    assert stop is not None and t0 + LATER_SHARE * 8.0 <= stop <= time.perf_counter() + LATER_SHARE * 8.0
    predictor.predict(prepared, box.points, box.normals, predictor.BaselineRanker(), top_k=1, ik=False,
                      timeout_s=8.0, support_plane=TABLE)
    assert stops[-1] is None


def test_the_service_baseline_matches_the_configurations_prepared_with_the_hand(
        box: Cloud, monkeypatch: pytest.MonkeyPatch) -> None:
    """The hand's configuration table is built when the hand is prepared; the service's baseline ranks with it
    whatever the request's seed, where the proposals of a seed of their own build a table of that seed."""
    import unigrasp.grasp.proposals as proposals
    from unigrasp.inference.hands import prepare_hand
    from unigrasp.inference.predictor import BaselineRanker

    prepared = prepare_hand(load_catalog_hand("allegro-3f"))
    built: list[int] = []
    order = proposals._coverage_order

    def spy(F: np.ndarray, n: int) -> np.ndarray:
        built.append(n)
        return order(F, n)

    monkeypatch.setattr(proposals, "_coverage_order", spy)
    for seed in (1, 2, 3):
        assert len(BaselineRanker().rank(prepared, box, seed=seed).sets)
    assert built == []
    proposals.propose(prepared.hand, box.points, box.normals, seed=7)
    assert built  # a table of seed 7


def test_a_network_list_without_grasps_is_followed_by_the_baseline(box: Cloud) -> None:
    """method pssn: when the network's sets hold no valid grasp, the verifier goes on with the baseline's ranking
    (less the network's sets) and says so per grasp; with fallback off the answer is the network's alone."""
    from unigrasp.inference.hands import PreparedHand, prepare_hand
    from unigrasp.inference.predictor import predict

    hand = load_catalog_hand("allegro-3f")
    prepared = prepare_hand(hand)
    # the network's "sets": three points in a row on the box's top face, never a grasp
    top = np.flatnonzero(box.points[:, 2] > box.points[:, 2].max() - 1e-3)[:3]
    bad = np.array([top], dtype=np.int64)

    class Network:
        name, version = "net", "0"

        def rank(self, prepared: PreparedHand, cloud: Cloud, *, seed: int,
                 support_plane: tuple[np.ndarray, float] | None = None, deadline: float | None = None) -> Ranking:
            return Ranking(bad, np.ones(1), np.zeros(1, dtype=bool), np.zeros(1), 1, "pssn")

    alone = predict(prepared, box.points, box.normals, Network(), top_k=3, timeout_s=60.0, support_plane=TABLE,
                    fallback=False)
    assert alone.grasps == [] and alone.stats.candidates == 1
    pred = predict(prepared, box.points, box.normals, Network(), top_k=3, timeout_s=60.0, support_plane=TABLE)
    assert len(pred.grasps) == 3 and {g.source for g in pred.grasps} == {"baseline"}
    assert all(sorted(g.indices.tolist()) != sorted(top.tolist()) for g in pred.grasps)
    scores = [g.score for g in pred.grasps]
    assert scores == sorted(scores, reverse=True) and pred.stats.candidates > 1
    assert pred.stats.collision_free >= 3


def test_after_the_network_the_baseline_head_goes_in_the_network_point_order(box: Cloud) -> None:
    """From NETWORK_ORDER_FINGERS fingers on, the baseline's first ranking after the network's list has its head
    in the order of the network's stage-1 point scores (``by_point_scores``; for 3 fingers before the shape
    order); with fewer fingers, or a graph without point scores, it is the baseline's own order."""
    from unigrasp.grasp.baseline import by_point_scores
    from unigrasp.inference.hands import prepare_hand
    from unigrasp.inference.predictor import NETWORK_ORDER_FINGERS, NETWORK_ORDER_HEAD, AfterNetwork, BaselineRanker

    assert NETWORK_ORDER_FINGERS == 3
    scores = np.random.default_rng(0).normal(size=len(box.points))
    for name in ("allegro", "allegro-3f", "panda-hand"):
        prepared = prepare_hand(load_catalog_hand(name))
        k = prepared.hand.n_fingers
        listed = Ranking(np.zeros((0, k), dtype=np.int64), np.zeros(0), np.zeros(0, dtype=bool), np.zeros(0), 0)
        plain = AfterNetwork(prepared, box, support_plane=TABLE).next(listed, 0)
        got = AfterNetwork(prepared, box, support_plane=TABLE, point_scores=scores).next(listed, 0)
        assert plain is not None and got is not None and len(plain.sets) > NETWORK_ORDER_HEAD // 4
        if k < NETWORK_ORDER_FINGERS:
            assert np.array_equal(got.sets, plain.sets)
            continue
        assert not np.array_equal(got.sets, plain.sets)
        if k == 3:  # point order, then the shape order (whose misfits allegro-3f keeps: its index is not dense)
            raw = BaselineRanker(shape_order=False).rank(prepared, box, seed=0)
            again = BaselineRanker(shape_order=False).rank(prepared, box, seed=0, point_scores=scores)
            assert np.array_equal(again.sets, by_point_scores(raw, scores, NETWORK_ORDER_HEAD).sets)
            ordered = BaselineRanker().rank(prepared, box, seed=0, point_scores=scores)
            assert np.array_equal(got.sets, ordered.sets)
            continue
        assert np.array_equal(got.sets, by_point_scores(plain, scores, NETWORK_ORDER_HEAD).sets)
        head = got.sets[got.fc][:10]
        assert (np.diff(scores[head].sum(axis=1)) <= 1e-12).all()  # best summed point score first
        assert sorted(map(tuple, got.sets.tolist())) == sorted(map(tuple, plain.sets.tolist()))


def test_pose_rotations_point_the_approach_and_roll_about_it() -> None:
    rng = np.random.default_rng(0)
    a = np.array([0.0, 0.0, 1.0])
    to = rng.normal(size=(64, 3))
    to /= np.linalg.norm(to, axis=1, keepdims=True)
    to[0] = a  # no turn needed
    to[1] = -a  # a half turn, about any axis
    roll = rng.uniform(0, 2 * np.pi, 64)
    R = _rotations(a, to, roll)
    assert np.allclose(R @ a, to, atol=1e-12)
    assert np.allclose(R @ R.transpose(0, 2, 1), np.eye(3), atol=1e-12) and np.allclose(np.linalg.det(R), 1.0)
    # the roll turns a perpendicular vector about the target direction by that angle
    R0 = _rotations(a, to, np.zeros(64))
    u = np.array([1.0, 0.0, 0.0])
    c = np.einsum("bi,bi->b", R0 @ u, R @ u)
    assert np.allclose(c, np.cos(roll), atol=1e-9)


def test_the_drawn_sets_force_closure_stops_at_the_deadline(box: Cloud, monkeypatch: pytest.MonkeyPatch) -> None:
    """With a deadline, rank_baseline's force closure runs CLOSURE_CHUNK sets at a time and leaves out the sets
    it did not reach; without one (or with time enough) it ranks them all, the same ranking."""
    import time

    from unigrasp.grasp import baseline

    hand = load_catalog_hand("allegro")
    full = rank_baseline(hand, box, max_candidates=3000, proposals=False)
    assert full.enumerated == 3000
    later_deadline = rank_baseline(hand, box, max_candidates=3000, proposals=False, deadline=time.perf_counter() + 60)
    assert np.array_equal(later_deadline.sets, full.sets) and np.array_equal(later_deadline.quality, full.quality)
    assert rank_baseline(hand, box, max_candidates=3000, proposals=False, deadline=time.perf_counter()).enumerated == 0
    # a clock that passes the deadline after the second chunk: two chunks are ranked, the same sets as the
    # full ranking's among the first 2 * CLOSURE_CHUNK drawn
    ticks = iter([0.0, 0.5, 2.0])
    monkeypatch.setattr(baseline.time, "perf_counter", lambda: next(ticks, 9.0))
    part = rank_baseline(hand, box, max_candidates=3000, proposals=False, deadline=1.0)
    assert part.enumerated == 2 * baseline.CLOSURE_CHUNK
    kept = {tuple(x) for x in part.sets.tolist()}
    assert kept and kept < {tuple(x) for x in full.sets.tolist()}
    assert np.all(np.diff(part.scores) <= 0)

"""Verification in rank order: the quick first pass of the service and the oracle's full search after it."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest
from boxes import box_on_table

import unigrasp.grasp.verify as verify
from unigrasp.constants import CONTACT_TOL_M
from unigrasp.grasp.baseline import Ranking, rank_baseline
from unigrasp.grasp.clearance import clears_support
from unigrasp.grasp.collision import hand_collides
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.hands.sources.catalog import load_catalog_hand

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


@pytest.fixture(scope="module")
def box() -> Cloud:
    return Cloud(*box_on_table((0.05, 0.04, 0.08)))


def _spy(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """Record every oracle call of verify_ranked: its sets and its effort."""
    calls: list[dict[str, Any]] = []

    def recording(hand: Any, cloud: Cloud, sets: np.ndarray, **kw: Any) -> Any:
        calls.append({"sets": np.array(sets), "ik_retry_seeds": kw["ik_retry_seeds"],
                      "collision_retries": kw["collision_retries"], "ik_orders": kw["ik_orders"]})
        return validate(hand, cloud, sets, **kw)

    monkeypatch.setattr(verify, "validate", recording)
    return calls


def test_a_given_closure_gives_the_verdict_of_computing_it(box: Cloud) -> None:
    hand = load_catalog_hand("allegro-3f")
    r = rank_baseline(hand, box, max_candidates=500)
    sets = r.sets[:40]
    a = validate(hand, box, sets, support_plane=TABLE)
    b = validate(hand, box, sets, support_plane=TABLE, closure=(r.fc[:40], r.quality[:40]))
    assert a.valid.tolist() == b.valid.tolist() and a.ik_success.tolist() == b.ik_success.tolist()
    assert np.allclose(a.quality, b.quality)
    with pytest.raises(ValueError, match="closure must be"):
        validate(hand, box, sets, closure=(r.fc[:3], r.quality[:3]))


def test_the_full_search_runs_only_on_what_the_quick_pass_rejected(box: Cloud,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """Asked for more grasps than the list holds, every set gets the quick pass, then exactly the rejected
    ones the oracle's full search; the grasps come back in rank order, each valid for the oracle."""
    hand = load_catalog_hand("allegro-3f")
    r = rank_baseline(hand, box, max_candidates=500, support_plane=TABLE)
    n = 48
    calls = _spy(monkeypatch)
    done = verify.verify_ranked(hand, box, r.sets[:n], r.scores[:n], top_k=n, deadline=time.perf_counter() + 600,
                                support_plane=TABLE, closure=(r.fc[:n], r.quality[:n]), quick_first=True)
    is_quick = [c["ik_retry_seeds"] == 0 and c["collision_retries"] == 0 for c in calls]
    n_quick = sum(is_quick)
    assert is_quick == [True] * n_quick + [False] * (len(calls) - n_quick)  # the quick pass comes first
    quick, full = calls[:n_quick], calls[n_quick:]
    assert full  # some sets failed the quick pass and got the full search
    checked = np.concatenate([c["sets"] for c in quick])
    assert done.evaluated == len(checked)
    assert all(c["ik_retry_seeds"] == verify.FULL_EFFORT.ik_retry_seeds for c in full)
    # the quick pass tries every finger order in one pass (from 4 fingers); the full search is the oracle's
    assert all(c["ik_orders"] == "union" for c in quick) and all(c["ik_orders"] == "both" for c in full)
    rejected = np.concatenate([c["sets"] for c in full]) if full else np.zeros((0, 3), dtype=int)
    returned = {tuple(sorted(r.sets[i])) for i in done.order}
    again_checked = {tuple(sorted(s)) for s in rejected}
    passed_quick = {tuple(sorted(s)) for s in checked} - again_checked
    assert again_checked <= {tuple(sorted(s)) for s in checked}  # the full search only on the quick pass's sets
    assert passed_quick <= returned <= passed_quick | again_checked  # what it found valid is returned, nothing else
    assert done.order == sorted(done.order) and done.stats.collision_free == len(done.grasps)
    assert len(done.grasps) > 0 and done.stats.ik_solved <= done.evaluated
    # Each grasp is what the oracle accepts: its pads on its contacts, nothing in the box or the table. (Not
    # validate() again: the full search's retries are seeded per batch, and another seed may miss a set.)
    for g in done.grasps:
        assert g.R is not None and g.t is not None and g.x is not None and g.pads is not None
        Rl, pl = hand.tree.link_poses(g.x[None], hand.tip_links)
        tips = (np.einsum("kij,kj->ki", Rl[0], g.pads) + pl[0]) @ g.R.T + g.t
        assert np.linalg.norm(tips - box.points[g.indices], axis=1).max() < CONTACT_TOL_M
        assert not hand_collides(hand, g.R[None], g.t[None], g.x[None], box.points, TABLE,
                                 contacts=box.points[g.indices][None])[0]


def test_the_full_search_takes_the_quick_passs_near_misses_first(box: Cloud, monkeypatch: pytest.MonkeyPatch) -> None:
    """The sets the quick pass rejected go to the full search with those whose best attempt came within
    NEAR_MISS_M of every contact first, each group in rank order; NEAR_MISS_M = 0 keeps the rank order."""
    hand = load_catalog_hand("jaco-3f")  # on this box its quick pass misses some sets by more, some by less
    r = rank_baseline(hand, box, max_candidates=500, support_plane=TABLE)
    r = Ranking(r.sets[r.fc], r.scores[r.fc], r.fc[r.fc], r.quality[r.fc], r.enumerated)
    n = 96
    for near_m in (verify.NEAR_MISS_M, 0.0):
        monkeypatch.setattr(verify, "NEAR_MISS_M", near_m)
        calls: list[tuple[bool, np.ndarray, np.ndarray, np.ndarray]] = []

        def recording(hand: Any, cloud: Cloud, sets: np.ndarray, calls: list[Any] = calls, **kw: Any) -> Any:
            v = validate(hand, cloud, sets, **kw)
            miss = np.full(len(sets), np.inf)
            if v.ik is not None:
                miss[v.ik_index] = v.ik.residual
            calls.append((kw["ik_retry_seeds"] == 0, np.array(sets), miss, v.valid))
            return v

        monkeypatch.setattr(verify, "validate", recording)
        verify.verify_ranked(hand, box, r.sets[:n], r.scores[:n], top_k=n, deadline=time.perf_counter() + 600,
                             support_plane=TABLE, closure=(r.fc[:n], r.quality[:n]), quick_first=True)
        rank = {tuple(sorted(x)): i for i, x in enumerate(r.sets[:n].tolist())}
        quick_miss = {tuple(sorted(x)): m for q, sets, miss, valid in calls if q
                      for x, m, ok in zip(sets.tolist(), miss, valid, strict=True) if not ok}
        full = [tuple(sorted(x)) for q, sets, _, _ in calls if not q for x in sets.tolist()]
        assert sorted(full) == sorted(quick_miss)  # every rejected set, once
        near = [quick_miss[x] < near_m for x in full]
        assert 0 < sum(near) < len(near) or near_m == 0.0
        assert near == sorted(near, reverse=True)  # the near misses first
        for part in (True, False):
            ranks = [rank[x] for x, is_near in zip(full, near, strict=True) if is_near == part]
            assert ranks == sorted(ranks)


def test_the_quick_pass_alone_when_it_finds_enough(box: Cloud, monkeypatch: pytest.MonkeyPatch) -> None:
    hand = load_catalog_hand("panda-hand")
    r = rank_baseline(hand, box, max_candidates=2000)
    calls = _spy(monkeypatch)
    done = verify.verify_ranked(hand, box, r.sets[:200], r.scores[:200], top_k=3,
                                deadline=time.perf_counter() + 600, closure=(r.fc[:200], r.quality[:200]),
                                quick_first=True)
    assert len(done.grasps) == 3
    assert calls and all(c["ik_retry_seeds"] == 0 and c["collision_retries"] == 0 for c in calls)
    quick_calls = len(calls)
    plain = verify.verify_ranked(hand, box, r.sets[:200], r.scores[:200], top_k=3,
                                 deadline=time.perf_counter() + 600, closure=(r.fc[:200], r.quality[:200]))
    assert len(calls) > quick_calls and len(plain.grasps) == 3  # without quick_first: the oracle's effort
    assert all(c["ik_retry_seeds"] == verify.FULL_EFFORT.ik_retry_seeds
               and c["collision_retries"] == verify.FULL_EFFORT.collision_retries for c in calls[quick_calls:])



def test_a_list_out_of_reach_gets_no_full_search_where_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    """search_unreached=False (the service's network list): where the quick pass's IK solves none of the sets
    (a 20 cm cube's antipodal pairs for an 8 cm gripper), the full search is not run; with the default it is.
    A list the quick pass partly solves still gets it (the test above, and here on the small box)."""
    hand = load_catalog_hand("panda-hand")
    big = Cloud(*box_on_table((0.2, 0.2, 0.2)))
    r = rank_baseline(hand, big, max_candidates=2000, support_plane=TABLE)
    n = 40
    runs = {}
    for search in (True, False):
        calls = _spy(monkeypatch)
        done = verify.verify_ranked(hand, big, r.sets[:n], r.scores[:n], top_k=10,
                                    deadline=time.perf_counter() + 600, support_plane=TABLE,
                                    closure=(r.fc[:n], r.quality[:n]), quick_first=True, search_unreached=search)
        runs[search] = [c["ik_retry_seeds"] == 0 for c in calls]
        assert done.stats.ik_solved == 0 and not done.grasps and done.stats.force_closure > 0
    assert runs[False] and all(runs[False])  # the quick pass only
    assert not all(runs[True])  # the full search ran on the same list
    small = Cloud(*box_on_table((0.05, 0.04, 0.08)))
    hand = load_catalog_hand("allegro-3f")
    r = rank_baseline(hand, small, max_candidates=500, support_plane=TABLE)
    calls = _spy(monkeypatch)
    done = verify.verify_ranked(hand, small, r.sets[:n], r.scores[:n], top_k=n, deadline=time.perf_counter() + 600,
                                support_plane=TABLE, closure=(r.fc[:n], r.quality[:n]), quick_first=True,
                                search_unreached=False)
    assert done.stats.ik_solved > 0 and not all(c["ik_retry_seeds"] == 0 for c in calls)


def test_a_batch_is_cut_to_what_fits_before_the_deadline(box: Cloud, monkeypatch: pytest.MonkeyPatch) -> None:
    """On a clock where checking a set takes 2 ms, a 100 ms budget and batches of 20, 40, 64: the second batch
    is cut to half the 30 sets that fit (29 where the quotient rounds down), each next one to half of what
    fits then, and the verification ends by the deadline (before session 26, the 40-set batch ran 20 ms over;
    a 5-finger batch of 64 runs a second)."""
    from types import SimpleNamespace

    hand = load_catalog_hand("allegro-3f")
    r = rank_baseline(hand, box, max_candidates=500, support_plane=TABLE)
    clock = {"now": 1000.0}
    sizes: list[int] = []

    def timed(h: Any, cloud: Cloud, sets: np.ndarray, **kw: Any) -> Any:
        sizes.append(len(sets))
        clock["now"] += 0.002 * len(sets)
        return validate(h, cloud, sets, **kw)

    monkeypatch.setattr(verify, "validate", timed)
    monkeypatch.setattr(verify, "time", SimpleNamespace(perf_counter=lambda: clock["now"]))
    n = 200
    deadline = clock["now"] + 0.1
    done = verify.verify_ranked(hand, box, r.sets[:n], r.scores[:n], top_k=n, deadline=deadline,
                                support_plane=TABLE, closure=(r.fc[:n], r.quality[:n]), first_batch=20)
    assert sizes[0] == 20 and sizes[1] in (14, 15) and sum(sizes) <= 50  # 14: the float quotient of 60 by 2 ms
    assert sizes[2] in (7, 8) and sizes[-1] == 1  # then ever smaller, to the last set that fits
    assert clock["now"] <= deadline + 1e-9 and done.stats.timed_out


def test_a_pace_estimates_an_effort_it_has_not_measured_from_one_it_has() -> None:
    """Unmeasured: no estimate. The full search's rate, before it ran, is the quick pass's times the ratio of
    the IK problems each effort poses and the margin; a measured rate keeps its least, floored at the cheaper
    effort's times the ratio; 0 sets fit where one would not end."""
    pace = verify.Pace()
    assert pace.of(verify.FULL_EFFORT) is None and pace.sets_before(verify.QUICK_EFFORT, 1.0) is None
    pace.record(verify.QUICK_EFFORT, 0.004)
    pace.record(verify.QUICK_EFFORT, 0.002)
    pace.record(verify.QUICK_EFFORT, 0.003)
    assert pace.of(verify.QUICK_EFFORT) == 0.002
    ratio = verify.problems(verify.FULL_EFFORT) / verify.problems(verify.QUICK_EFFORT)
    assert ratio == 12  # (1 + 3 IK retry seeds) x (1 + 2 collision retry rounds) against one attempt
    assert pace.of(verify.FULL_EFFORT) == pytest.approx(0.002 * 12 * verify.ESTIMATE_MARGIN)
    assert verify.ESTIMATE_MARGIN == 2.0
    assert pace.sets_before(verify.FULL_EFFORT, 0.1) == 2 and pace.sets_before(verify.FULL_EFFORT, 0.04) == 0
    pace.record(verify.FULL_EFFORT, 0.03)
    assert pace.of(verify.FULL_EFFORT) == 0.03  # measured: the estimate no longer applies
    pace.record(verify.FULL_EFFORT, 0.005)  # a batch of near misses, solved at once
    assert pace.of(verify.FULL_EFFORT) == pytest.approx(0.024)  # floored at the quick pass's rate x 12
    assert pace.of(verify.QUICK_EFFORT) == 0.002  # the dearer effort sets no floor for the cheaper


def test_the_full_searchs_first_batch_is_cut_at_the_quick_passs_pace(box: Cloud,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """On a clock where the quick pass costs 1 ms a set and the full search 12 ms: with 60.5 ms left after the
    quick pass, the full search's first batch holds 1 set, half the 2 that fit at the estimate of 24 ms (uncut
    it held 20, 240 ms); the next ones half of what fits at the measured 12 ms; no set is begun that would not
    end in time, and the verification ends by the deadline."""
    from types import SimpleNamespace

    hand = load_catalog_hand("allegro-3f")
    r = rank_baseline(hand, box, max_candidates=500, support_plane=TABLE)
    clock = {"now": 1000.0}
    calls: list[tuple[int, int]] = []

    def timed(h: Any, cloud: Cloud, sets: np.ndarray, **kw: Any) -> Any:
        calls.append((kw["ik_retry_seeds"], len(sets)))
        clock["now"] += (0.001 if kw["ik_retry_seeds"] == 0 else 0.012) * len(sets)
        return validate(h, cloud, sets, **kw)

    monkeypatch.setattr(verify, "validate", timed)
    monkeypatch.setattr(verify, "time", SimpleNamespace(perf_counter=lambda: clock["now"]))
    n = 48
    fc = r.fc[:n]
    quick_sets = int(clears_support(hand, box.points, box.normals, r.sets[:n][fc], TABLE).sum())
    deadline = clock["now"] + 0.001 * quick_sets + 0.0605
    pace = verify.Pace()
    done = verify.verify_ranked(hand, box, r.sets[:n], r.scores[:n], top_k=n, deadline=deadline, support_plane=TABLE,
                                closure=(fc, r.quality[:n]), first_batch=20, quick_first=True, pace=pace)
    quick = [size for seeds, size in calls if seeds == 0]
    full = [size for seeds, size in calls if seeds > 0]
    assert sum(quick) == quick_sets
    assert full == [1, 2, 1, 1], calls  # 5 sets of 12 ms in 60.5 ms, then none fits in the 0.5 ms left
    assert clock["now"] <= deadline and done.stats.timed_out
    assert pace.of(verify.QUICK_EFFORT) == pytest.approx(0.001) and pace.of(verify.FULL_EFFORT) == pytest.approx(0.012)


class _Once:
    """A Later that gives one ranking, then none."""

    def __init__(self, second: Ranking) -> None:
        self.second: Ranking | None = second

    def left(self) -> bool:
        return self.second is not None

    def next(self, last: Ranking, found: int, until: float | None = None) -> Ranking | None:
        out, self.second = self.second, None
        return out


@pytest.mark.parametrize("defer", [True, False])
def test_the_full_searches_wait_for_the_later_rankings_quick_passes(box: Cloud, monkeypatch: pytest.MonkeyPatch,
                                                                    defer: bool) -> None:
    """verify_rankings with deferred full searches: the quick passes of the first ranking and of the next one come
    before any full search, then each ranking's rejected sets get theirs, the first ranking's first; without, each
    ranking's full search follows its own quick pass. Either way every set is counted once and the grasps are the
    same sets (the searches are seeded by position, so the grasps may differ where a batch starts elsewhere)."""
    from unigrasp.grasp.baseline import verify_rankings

    hand = load_catalog_hand("allegro-3f")
    r = rank_baseline(hand, box, max_candidates=500, support_plane=TABLE)
    r = Ranking(r.sets[r.fc], r.scores[r.fc], r.fc[r.fc], r.quality[r.fc], r.enumerated)
    first, second = (Ranking(r.sets[a:b], r.scores[a:b], r.fc[a:b], r.quality[a:b], b - a)
                     for a, b in ((0, 40), (40, 80)))
    calls = _spy(monkeypatch)
    done = verify_rankings(hand, box, first, _Once(second), top_k=80, deadline=time.perf_counter() + 600,
                           support_plane=TABLE, defer_full_search=defer)
    owner = {tuple(sorted(x)): i // 40 for i, x in enumerate(r.sets[:80].tolist())}
    steps = [(c["ik_retry_seeds"] == 0, owner[tuple(sorted(c["sets"][0]))]) for c in calls]
    runs = [s for i, s in enumerate(steps) if i == 0 or s != steps[i - 1]]  # (quick?, ranking) in call order
    assert runs == ([(True, 0), (True, 1), (False, 0), (False, 1)] if defer else
                    [(True, 0), (False, 0), (True, 1), (False, 1)])
    assert all(owner[tuple(sorted(x))] == ranking for c, (_, ranking) in zip(calls, steps, strict=True)
               for x in c["sets"])  # no oracle call mixes the rankings' sets
    assert done.stats.candidates == 80 and done.stats.force_closure == 80 and done.evaluated <= 80
    assert done.stats.collision_free == len(done.grasps) > 0
    assert len({tuple(sorted(g.indices)) for g in done.grasps}) == len(done.grasps)
    scores = [g.score for g in done.grasps]
    assert scores == sorted(scores, reverse=True)

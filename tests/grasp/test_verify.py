"""Verification in rank order: the quick first pass of the service and the oracle's full search after it."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest
from boxes import box_on_table

import unigrasp.grasp.verify as verify
from unigrasp.constants import CONTACT_TOL_M
from unigrasp.grasp.baseline import rank_baseline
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


class _OneMore:
    """A Later with one ranking after the first."""

    def __init__(self, ranking: Any) -> None:
        self.ranking: Any = ranking

    def left(self) -> bool:
        return self.ranking is not None

    def next(self, last: Any, found: int) -> Any:
        r, self.ranking = self.ranking, None
        return r


@pytest.mark.parametrize("defer", [False, True])
def test_the_first_rankings_full_search_waits_for_the_later_ones(box: Cloud, monkeypatch: pytest.MonkeyPatch,
                                                                 defer: bool) -> None:
    """verify_rankings(defer_first=True), as the service runs the network's list before the baseline's: the
    first ranking gets its quick pass, the later ranking its quick pass and full search, and only then the
    first ranking's rejected sets their full search. Without it the first ranking's full search comes second.
    Either way every set is counted once in the stats, and the grasps are those the oracle accepts."""
    from unigrasp.grasp.baseline import Ranking, verify_rankings

    hand = load_catalog_hand("allegro-3f")
    r = rank_baseline(hand, box, max_candidates=500, support_plane=TABLE)
    n = 40

    def part(lo: int, source: str) -> Ranking:
        s = slice(lo, lo + n)
        return Ranking(r.sets[s], r.scores[s], r.fc[s], r.quality[s], n, source)

    first, second = part(0, "first"), part(n, "second")
    calls = _spy(monkeypatch)
    done = verify_rankings(hand, box, first, _OneMore(second), top_k=2 * n, deadline=time.perf_counter() + 600,
                           support_plane=TABLE, defer_first=defer)
    of_first = {tuple(s) for s in first.sets.tolist()}
    phases = []  # (ranking, pass) of each oracle call, consecutive repeats merged
    for c in calls:
        rows = {tuple(s) for s in c["sets"].tolist()}
        phase = ("first" if rows <= of_first else "second", "quick" if c["ik_retry_seeds"] == 0 else "full")
        assert rows <= of_first or not rows & of_first  # a call never mixes the two rankings
        if not phases or phases[-1] != phase:
            phases.append(phase)
    want = [("first", "quick"), ("second", "quick"), ("second", "full"), ("first", "full")] if defer else \
        [("first", "quick"), ("first", "full"), ("second", "quick"), ("second", "full")]
    assert phases == want
    assert done.stats.candidates == 2 * n and done.ranked == 2 * n
    assert done.stats.collision_free == len(done.grasps) and done.stats.ik_solved <= 2 * n
    sources = [g.source for g in done.grasps]
    assert set(sources) == {"first", "second"}
    for g in done.grasps:  # each a solution the oracle accepts: pads on the contacts, nothing collides
        assert g.R is not None and g.t is not None and g.x is not None and g.pads is not None
        Rl, pl = hand.tree.link_poses(g.x[None], hand.tip_links)
        tips = (np.einsum("kij,kj->ki", Rl[0], g.pads) + pl[0]) @ g.R.T + g.t
        assert np.linalg.norm(tips - box.points[g.indices], axis=1).max() < CONTACT_TOL_M
        assert not hand_collides(hand, g.R[None], g.t[None], g.x[None], box.points, TABLE,
                                 contacts=box.points[g.indices][None])[0]

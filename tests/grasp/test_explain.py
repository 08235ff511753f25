"""The baseline explains itself: stage counts that form a funnel, and a hint for each cause of missing grasps,
on constructed cases (a cloud in millimetres, a support plane above the object, no time, a too large object)
and on constructed counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from boxes import box_on_table
from typer.testing import CliRunner

from unigrasp.cli import app
from unigrasp.clouds.check import units_problem
from unigrasp.clouds.io import write_cloud
from unigrasp.errors import ImplausibleCloudError
from unigrasp.grasp.baseline import PlanResult, plan_baseline
from unigrasp.grasp.explain import explain, hand_opening, narrowest_width
from unigrasp.grasp.verify import VerifyStats
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.sources.catalog import load_catalog_hand
from unigrasp.hands.sources.procedural import generate_gripper, sample_spec
from unigrasp.inference.predictor import preprocess

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def _box(extents: tuple[float, float, float], n: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Surface points and outward normals of a box standing on the plane z = 0."""
    return box_on_table(extents, n)


@pytest.fixture(scope="module")
def panda() -> Hand:
    return load_catalog_hand("panda-hand")


@pytest.fixture(scope="module")
def gripper() -> Hand:
    seed = next(i for i in range(100) if sample_spec(i).n_fingers == 2 and sample_spec(i).n_independent == 1)
    name, text = generate_gripper(seed)
    return load_hand(text.encode(), filename=f"{name}.urdf")


def _codes(hand: Hand, res: PlanResult, top_k: int, pts: np.ndarray,
           plane: tuple[np.ndarray, float] | None = None) -> list[str]:
    hints = explain(res.stats, returned=len(res.grasps), top_k=top_k, evaluated=res.candidates_evaluated,
                    points=pts, support_plane=plane, hand=hand, timeout_s=1.0)
    return [h.code for h in hints]


def _funnel(res: PlanResult) -> list[int]:
    s = res.stats
    return [s.candidates, s.force_closure, res.candidates_evaluated, s.ik_solved, s.collision_free, len(res.grasps)]


@pytest.mark.parametrize("which", ["panda", "gripper"])
def test_stage_counts_form_a_funnel(which: str, request: pytest.FixtureRequest) -> None:
    """candidates >= in force closure >= checked >= IK solved >= collision free >= returned, found or not."""
    hand = request.getfixturevalue(which)
    pts, nrm = _box((0.04, 0.04, 0.06))
    for plane in (TABLE, (np.array([0.0, 0.0, 1.0]), 0.5)):  # a table under the box, and one above it
        res = plan_baseline(hand, pts, nrm, top_k=3, support_plane=plane, timeout_s=1.0, max_candidates=500)
        counts = _funnel(res)
        assert counts == sorted(counts, reverse=True), counts
        assert res.stats.below_support <= res.stats.force_closure
        assert set(res.stats.as_dict()) == {"candidates", "force_closure", "ik_solved", "collision_free", "timed_out"}
    assert _funnel(res)[-1] == 0  # above the box nothing is valid


def test_cloud_in_millimetres_gets_the_units_hint(tmp_path: Path) -> None:
    """The command line says what the service would refuse the cloud for, in the service's own words."""
    pts, nrm = _box((50.0, 40.0, 80.0))  # millimetres
    cloud = tmp_path / "box_mm.ply"
    write_cloud(cloud, pts, nrm)
    r = CliRunner().invoke(app, ["grasp", "plan", "panda-hand", str(cloud), "--top-k", "2", "--timeout", "0.3",
                                 "-o", str(tmp_path / "g.json")])
    assert r.exit_code == 0, r.output
    assert "stages: " in r.output and " candidates, " in r.output and " IK solved, " in r.output
    assert "hint (cloud-too-large)" in r.output and "divide the points by 1000" in r.output
    with pytest.raises(ImplausibleCloudError) as refused:
        preprocess(pts, nrm)
    message = units_problem(pts)
    assert message is not None and str(refused.value) == message  # one check, written once


def test_tiny_cloud_gets_the_units_hint(panda: Hand) -> None:
    pts, _ = _box((0.004, 0.003, 0.002))  # 4 mm: kilometres, or not an object
    hints = explain(VerifyStats(), returned=0, top_k=1, evaluated=0, points=pts, hand=panda)
    assert hints[0].code == "cloud-too-small"


def test_support_plane_above_the_object(panda: Hand) -> None:
    pts, nrm = _box((0.05, 0.04, 0.08))
    plane = (np.array([0.0, 0.0, 1.0]), 0.5)
    res = plan_baseline(panda, pts, nrm, top_k=1, support_plane=plane, timeout_s=2.0, max_candidates=300)
    assert res.grasps == [] and res.stats.force_closure > 0
    assert res.stats.below_support == res.stats.force_closure
    codes = _codes(panda, res, 1, pts, plane)
    assert codes[0] == "below-support-plane"
    # the same object on a table at its base: no candidate is below it, no such hint
    res = plan_baseline(panda, pts, nrm, top_k=1, support_plane=TABLE, timeout_s=5.0, max_candidates=300)
    assert res.stats.below_support == 0 and len(res.grasps) == 1 and _codes(panda, res, 1, pts, TABLE) == []


def test_object_too_flat_for_the_fingers() -> None:
    """A 1 mm plate: every pair in force closure has a contact too low for the Robotiq 2F-140's fingers
    (unigrasp.grasp.clearance, with the pads' distal points too: its pads are long and flat, so they neither
    roll nor tip onto an edge), none goes to the oracle and the hint says why; a 1 cm plate gets a grasp.
    (The Panda's pads tip onto their end edges, which reach a 1 mm plate's sides within the tolerances.)"""
    hand = load_catalog_hand("robotiq-2f-140")
    pts, nrm = _box((0.05, 0.04, 0.001))
    res = plan_baseline(hand, pts, nrm, top_k=1, support_plane=TABLE, timeout_s=5.0, max_candidates=300)
    assert res.stats.force_closure > 0 and res.stats.too_low == res.stats.force_closure
    assert res.candidates_evaluated == 0 and not res.grasps
    assert _codes(hand, res, 1, pts, TABLE) == ["too-close-to-support"]
    pts, nrm = _box((0.05, 0.04, 0.01))
    res = plan_baseline(hand, pts, nrm, top_k=1, support_plane=TABLE, timeout_s=5.0, max_candidates=300)
    assert 0 < res.stats.too_low < res.stats.force_closure and len(res.grasps) == 1


def test_no_time_left_for_the_verifier(panda: Hand) -> None:
    pts, nrm = _box((0.05, 0.04, 0.08))
    res = plan_baseline(panda, pts, nrm, top_k=1, support_plane=TABLE, timeout_s=0.0, max_candidates=300)
    assert res.timed_out and res.candidates_evaluated == 0
    assert _codes(panda, res, 1, pts, TABLE) == ["budget-spent-before-ik"]


def test_object_too_large_for_the_hand(panda: Hand) -> None:
    pts, nrm = _box((0.3, 0.3, 0.3))
    assert narrowest_width(pts) == pytest.approx(0.3, abs=1e-6) and hand_opening(panda) < 0.3
    res = plan_baseline(panda, pts, nrm, top_k=1, support_plane=TABLE, timeout_s=0.5, max_candidates=300)
    assert res.stats.ik_solved == 0 and res.candidates_evaluated > 0
    hints = explain(res.stats, returned=0, top_k=1, evaluated=res.candidates_evaluated, points=pts,
                    support_plane=TABLE, hand=panda)
    assert hints[0].code == "ik-never-converged" and "too large for this hand" in hints[0].message


@pytest.mark.parametrize(("stats", "evaluated", "returned", "expected"), [
    (VerifyStats(candidates=0), 0, 0, ["no-candidates"]),
    (VerifyStats(candidates=500, force_closure=0), 0, 0, ["no-force-closure"]),
    (VerifyStats(500, 200, 40, 0, False), 200, 0, ["all-collide", "candidates-exhausted"]),
    (VerifyStats(500, 200, 40, 0, True), 64, 0, ["all-collide", "budget-spent"]),
    (VerifyStats(500, 200, 0, 0, True), 64, 0, ["ik-never-converged", "budget-spent"]),
    (VerifyStats(500, 200, 150, 2, True), 192, 2, ["budget-spent"]),
    (VerifyStats(500, 200, 150, 2, False), 200, 2, ["candidates-exhausted"]),
    (VerifyStats(500, 200, 0, 0, True), 0, 0, ["budget-spent-before-ik"]),
    (VerifyStats(500, 200, 150, 12, False), 64, 5, []),  # found top_k: nothing to explain
])
def test_each_count_pattern_has_its_hint(stats: VerifyStats, evaluated: int, returned: int, expected: list[str],
                                         panda: Hand) -> None:
    pts, _ = _box((0.05, 0.04, 0.08), n=256)
    hints = explain(stats, returned=returned, top_k=5, evaluated=evaluated, points=pts, hand=panda)
    assert [h.code for h in hints] == expected
    assert all(h.message for h in hints)

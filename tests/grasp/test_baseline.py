"""The analytic baseline and the planner CLI: grasps in the API's response form that check out."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from boxes import box_on_table
from typer.testing import CliRunner

from unigrasp.cli import app
from unigrasp.clouds.io import write_cloud
from unigrasp.clouds.normals import estimate_normals
from unigrasp.constants import CONTACT_TOL_M
from unigrasp.grasp.baseline import plan_baseline
from unigrasp.grasp.proposals import propose
from unigrasp.grasp.response import pose_from_json
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.sources.catalog import load_catalog_hand

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def _touching(hand: Hand, x: np.ndarray, pads: np.ndarray) -> np.ndarray:
    """(k, 3) the points ``pads`` (k, 3) of the tip links (their frames) at joints x, in the hand's root frame."""
    R, p = hand.tree.link_poses(np.atleast_2d(x), hand.tip_links)
    out: np.ndarray = np.einsum("kij,kj->ki", R[0], pads) + p[0]
    return out


@pytest.fixture(scope="module")
def box_cloud() -> tuple[np.ndarray, np.ndarray]:
    return box_on_table((0.05, 0.04, 0.08))


@pytest.mark.parametrize("name", ["panda-hand", "allegro-3f"])
def test_baseline_finds_valid_grasps_best_quality_first(name: str, box_cloud: tuple[np.ndarray, np.ndarray]) -> None:
    hand = load_catalog_hand(name)
    pts, _nrm = box_cloud
    res = plan_baseline(hand, pts, None, top_k=3, support_plane=TABLE, timeout_s=20)  # estimated normals
    assert len(res.grasps) == 3 and not res.timed_out
    assert res.candidates_evaluated >= 3 and res.candidates_in_closure >= res.candidates_evaluated
    # Best first within each source (heuristic sets, the hand's proposals: interleaved, see rank_baseline).
    prop = {tuple(np.sort(s)) for s in propose(hand, pts, estimate_normals(pts))}
    for source in (True, False):
        q = [g.quality for g in res.grasps if (tuple(np.sort(g.indices)) in prop) == source]
        assert q == sorted(q, reverse=True)
    scores = [g.score for g in res.grasps]
    assert scores == sorted(scores, reverse=True)
    for g in res.grasps:  # the points that touch: the grasp's pads (contact offsets, distal or rolled points)
        assert g.pads is not None
        err = np.linalg.norm(_touching(hand, g.x, g.pads) @ g.R.T + g.t - pts[g.indices], axis=1)
        assert err.max() < CONTACT_TOL_M


def test_baseline_gives_up_at_the_timeout(box_cloud: tuple[np.ndarray, np.ndarray]) -> None:
    hand = load_catalog_hand("allegro-3f")
    pts, nrm = box_cloud
    res = plan_baseline(hand, pts, nrm, top_k=100, support_plane=TABLE, timeout_s=0.0)
    assert res.timed_out and res.grasps == [] and res.candidates_evaluated == 0


def test_plan_cli_writes_the_api_response_form(tmp_path: Path, box_cloud: tuple[np.ndarray, np.ndarray]) -> None:
    pts, nrm = box_cloud
    cloud = tmp_path / "box.ply"
    write_cloud(cloud, pts, nrm)
    out = tmp_path / "grasps.json"
    r = CliRunner().invoke(app, ["grasp", "plan", "panda-hand", str(cloud), "--top-k", "2",
                                 "--support-plane", "0,0,1,0", "-o", str(out)])
    assert r.exit_code == 0, r.output
    body = json.loads(out.read_text())
    assert set(body) == {"hand_id", "model", "grasps", "candidates_evaluated", "stats", "timing_ms"}
    assert body["stats"]["collision_free"] >= 2 and body["stats"]["force_closure"] >= body["stats"]["ik_solved"]
    hand = load_catalog_hand("panda-hand")
    assert len(body["grasps"]) == 2
    for rank, g in enumerate(body["grasps"], start=1):
        assert g["rank"] == rank
        assert set(g["joint_positions"]) == set(hand.joint_names)  # every non-fixed joint, mimic included
        assert [c["finger"] for c in g["contacts"]] == [f.name for f in hand.fingers]
        assert abs(np.linalg.norm(g["hand_pose"]["orientation"]) - 1) < 1e-9
        assert abs(np.linalg.norm(g["approach"]) - 1) < 1e-9
        # Outside check: put the hand where the JSON says and look at its fingertips.
        R, t = pose_from_json(g["hand_pose"])
        x = np.array([g["joint_positions"][j] for j in hand.tree.independent])
        p = _touching(hand, x, np.array([c["pad_offset"] for c in g["contacts"]]))
        for c, tip in zip(g["contacts"], p @ R.T + t, strict=True):
            assert np.linalg.norm(tip - np.array(c["point"])) < CONTACT_TOL_M
            assert np.allclose(c["point"], pts[c["index"]])
    png = tmp_path / "grasps.png"
    r = CliRunner().invoke(app, ["grasp", "render", "panda-hand", str(cloud), "--grasps", str(out), "-o", str(png)])
    assert r.exit_code == 0, r.output
    assert png.stat().st_size > 10_000


def test_plan_cli_refuses_bad_input(tmp_path: Path) -> None:
    bad = tmp_path / "bad.xyz"
    bad.write_text("1 2\n3 4\n")
    r = CliRunner().invoke(app, ["grasp", "plan", "panda-hand", str(bad), "-o", str(tmp_path / "g.json")])
    assert r.exit_code == 2
    r = CliRunner().invoke(app, ["grasp", "plan", "panda-hand", str(bad), "--support-plane", "0,0,0,1", "-o", "x"])
    assert r.exit_code == 2 and "support-plane" in r.output


def test_by_point_scores_orders_the_head_in_closure_by_summed_point_scores() -> None:
    """The baseline's head in the order of its sets' summed point scores (the network's stage-1 logits, as the
    service's fallback after the network's list): the head counts sets in force closure, those not in closure
    among them move with it, the tail keeps its order, and the scores stay non-increasing."""
    from unigrasp.grasp.baseline import Ranking, by_point_scores

    sets = np.array([[0, 1], [2, 3], [4, 5], [6, 7], [8, 9], [1, 2]])
    fc = np.array([True, False, True, True, True, True])
    quality = np.array([0.9, 0.8, 0.7, 0.6, 0.5, 0.4])
    r = Ranking(sets, quality.copy(), fc, quality, 6, "baseline")
    points = np.zeros(10)
    points[[6, 7]] = 5.0  # set 3 sums highest, then set 1 (not in closure), then set 2
    points[[2, 3]] = 2.0
    points[[4, 5]] = 1.0
    out = by_point_scores(r, points, head=3)  # the first 3 in closure: rows 0, 2, 3 (and row 1 among them)
    assert out.sets.tolist() == [[6, 7], [2, 3], [4, 5], [0, 1], [8, 9], [1, 2]]
    assert out.fc.tolist() == [True, False, True, True, True, True]
    assert out.quality.tolist() == [0.6, 0.8, 0.7, 0.9, 0.5, 0.4]
    assert (np.diff(out.scores) <= 0).all() and out.source == "baseline" and out.enumerated == 6
    assert by_point_scores(r, points, head=1) is r  # nothing to reorder

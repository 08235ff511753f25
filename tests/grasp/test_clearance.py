"""Support-plane clearance (unigrasp.grasp.clearance), the IK's preference for solutions above the table, and
the 3-finger proposals' out-of-plane test."""

from __future__ import annotations

import numpy as np
import pytest
from boxes import box_on_table
from scipy.spatial.transform import Rotation

from unigrasp.grasp.clearance import clearance_table, clears_support, elevations, exact_need
from unigrasp.grasp.collision import LINK_TOL_M, below_plane, collision_model, distal_links, reaches_below
from unigrasp.grasp.heuristics import enumerate_candidates
from unigrasp.grasp.ik import solve_ik
from unigrasp.grasp.oracle import Cloud, validate
from unigrasp.grasp.proposals import out_of_plane, propose
from unigrasp.hands.sources.catalog import load_catalog_hand

TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


def _rigid_hull_vertices(hand, f: int) -> np.ndarray:
    """Hull vertices (from the link meshes, not the collision model) of the links on the same joint as finger
    f's tip, in the tip frame at the central configuration."""
    tip = int(hand.tip_links[f])
    names = [n for n, g in distal_links(hand).items() if g == f
             and hand.tree.link_joint[hand.tree.link_index(n)] == hand.tree.link_joint[tip]]
    names = names or [hand.tree.link_names[tip]]
    idx = [hand.tree.link_index(n) for n in names]
    R, p = hand.tree.link_poses(hand.central[None], np.r_[tip, idx])
    out = []
    for i, n in enumerate(names):
        v = np.asarray(hand.link_meshes[n].convex_hull.vertices)
        out.append((v @ R[0, i + 1].T + p[0, i + 1] - p[0, 0]) @ R[0, 0])
    return np.vstack(out)


@pytest.mark.parametrize("name", ["panda-hand", "jaco-3f"])
def test_need_equals_a_brute_force_roll_search(name: str) -> None:
    """need(elevation) against placing the phalanx with scipy rotations: the pad normal onto the inward
    surface normal, then every roll about it; the least depth of its lowest vertex below the contact."""
    hand = load_catalog_hand(name)
    need = exact_need(hand)
    el = elevations()
    for f in range(hand.n_fingers):
        w = _rigid_hull_vertices(hand, f) - hand.tip_offsets[f]
        n = hand.tip_normals[f] / np.linalg.norm(hand.tip_normals[f])
        for g in range(0, len(el), 9):
            m = np.array([np.cos(el[g]), 0.0, np.sin(el[g])])  # outward surface normal
            align, _ = Rotation.align_vectors([-m], [n])
            rolls = Rotation.from_rotvec(np.linspace(0, 2 * np.pi, 720, endpoint=False)[:, None] * m)
            depth = [-(r * align).apply(w)[:, 2].min() for r in rolls]
            assert need[f, g] == pytest.approx(min(depth), abs=1e-3), (f, np.degrees(el[g]))
    # the table allows for the IK's tilt: never more than the exact need
    assert (clearance_table(hand) <= need + 1e-12).all()


def test_sets_too_low_for_the_fingers_are_sets_the_oracle_rejects() -> None:
    """On a flat box (2 cm tall) most pairs have a contact too low for the Panda's fingers; the oracle (table at
    z = 0) finds no valid grasp among the sets the filter drops, and some among those it keeps."""
    hand = load_catalog_hand("panda-hand")
    cloud = Cloud(*box_on_table((0.05, 0.04, 0.02)))
    sets = enumerate_candidates(cloud.points, cloud.normals, 2, max_candidates=3000, seed=0)
    ok = clears_support(hand, cloud.points, cloud.normals, sets, TABLE)
    assert 0 < ok.sum() < len(ok)
    rng = np.random.default_rng(0)
    dropped, kept = sets[~ok], sets[ok]
    v_drop = validate(hand, cloud, dropped[rng.permutation(len(dropped))[:256]], support_plane=TABLE)
    v_keep = validate(hand, cloud, kept[rng.permutation(len(kept))[:256]], support_plane=TABLE)
    assert v_drop.force_closure.any()  # the dropped sets were candidates, not junk
    assert not v_drop.valid.any() and v_keep.valid.any()
    assert clears_support(hand, cloud.points, cloud.normals, sets, None).all()  # no plane, no filter


@pytest.mark.parametrize("name", ["robotiq-2f-140", "allegro-3f"])
def test_ik_prefers_solutions_above_the_table(name: str) -> None:
    """With the support plane the IK returns a solution above it for many sets where the plain IK's goes through
    it (two fingers: another roll about the contact axis; three: another finger assignment), and its ``clear``
    flags are the table test recomputed. Measured 2026-12-17 on this 4 cm box: robotiq-2f-140 5 -> 39 of 300
    sets, allegro-3f 22 -> 39."""
    hand = load_catalog_hand(name)
    cloud = Cloud(*box_on_table((0.06, 0.05, 0.04)))
    sets = enumerate_candidates(cloud.points, cloud.normals, hand.n_fingers, max_candidates=300, seed=1)
    c, m = cloud.points[sets], cloud.normals[sets]
    down = np.array([0.0, 0.0, -1.0])
    plain = solve_ik(hand, c, m, prefer=down)
    aware = solve_ik(hand, c, m, prefer=down, support_plane=TABLE)
    assert aware.clear is not None and plain.clear is None
    recomputed = ~below_plane(hand, aware.R, aware.t, aware.x, TABLE)
    np.testing.assert_array_equal(aware.clear[aware.success], recomputed[aware.success])
    plain_above = plain.success & ~below_plane(hand, plain.R, plain.t, plain.x, TABLE)
    assert aware.good.sum() >= plain_above.sum() + 10, (aware.good.sum(), plain_above.sum())
    assert aware.good[plain_above].mean() > 0.9  # what the plain IK had above the table stays above it


def test_out_of_plane_component_tells_mirrored_pads_apart() -> None:
    p = np.array([[0.0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]])
    n = np.array([[0.3, 0.3, 0.9], [-0.7, 0.3, 0.6], [0.3, -0.7, 0.6]])
    o = out_of_plane(p, n)
    np.testing.assert_allclose(o, n[:, 2])
    np.testing.assert_allclose(out_of_plane(p, n * [1, 1, -1]), -n[:, 2])
    assert np.isnan(out_of_plane(np.array([[0.0, 0, 0], [0.05, 0, 0], [0.1, 0, 0]]), n)).all()  # a line


def test_jaco_proposals_taken_from_above_the_table_validate_more_often() -> None:
    """The table test in ``propose`` keeps the sets the hand can take from above it: on a low box the oracle
    (table at z = 0) accepts a larger share of them than of the proposals made without it."""
    hand = load_catalog_hand("jaco-3f")
    cloud = Cloud(*box_on_table((0.06, 0.05, 0.05)))
    rates = []
    for plane in (None, TABLE):
        sets = propose(hand, cloud.points, cloud.normals, max_sets=200, support_plane=plane)
        assert len(sets)
        rates.append(validate(hand, cloud, sets[:128], support_plane=TABLE).valid.mean())
    assert rates[1] > rates[0], rates


@pytest.mark.parametrize("name", ["robotiq-3f", "jaco-3f"])  # jaco-3f: links of 4512 hull vertices
def test_reaches_below_equals_every_vertex(name: str) -> None:
    """The spheres-then-coarse-vertices plane test against every hull vertex of every piece, at three depths
    and for one configuration shared by all poses as well as one per pose."""
    hand = load_catalog_hand(name)
    rng = np.random.default_rng(0)
    B = 300
    R = Rotation.random(B, random_state=1).as_matrix()
    t = rng.uniform([-0.1, -0.1, -0.05], [0.1, 0.1, 0.25], (B, 3))
    model = collision_model(hand)
    for x in (rng.uniform(hand.lower, hand.upper, (B, hand.dof)), hand.central[None]):
        Rl, pl = hand.tree.link_poses(np.broadcast_to(x, (B, hand.dof)), model.links)  # one pose per piece
        brute = np.full(B, np.inf)
        for s in range(len(model.links)):
            v = model.verts[model.vert_start[s]:model.vert_start[s + 1]]
            world = np.einsum("bij,bkj->bki", R, np.einsum("bij,vj->bvi", Rl[:, s], v) + pl[:, s, None]) + t[:, None]
            brute = np.minimum(brute, world[..., 2].min(axis=1))
        for depth in (0.0, 0.002, 0.01):
            expect = brute < -depth
            assert 20 < expect.sum() < B - 20  # both kinds of pose are tested
            np.testing.assert_array_equal(reaches_below(hand, R, t, x, TABLE, depth), expect)
        np.testing.assert_array_equal(below_plane(hand, R, t, x, TABLE), brute < -LINK_TOL_M)

"""Collision: a hand placed through an object is caught, one clear of it is not; the test agrees with
trimesh's signed distance (an independent reference) on thin, round and concave links; the 5 mm
tolerance holds only around the contact points."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely
import trimesh

from unigrasp.grasp.collision import CONTACT_REGION_M, LINK_TOL_M, TIP_TOL_M, collision_model, hand_collides
from unigrasp.grasp.convex import CONCAVITY_M, MAX_FACETS, MAX_HULL_POINTS, convex_pieces
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.sources.catalog import load_catalog_hand


def _box_cloud(centre: np.ndarray, extents: tuple[float, float, float], n: int = 2000) -> np.ndarray:
    box = trimesh.creation.box(extents=extents)
    pts, _ = trimesh.sample.sample_surface(box, n, seed=0)
    return np.asarray(pts) + centre


def _with_mesh(hand: Hand, link: str, mesh: trimesh.Trimesh | None = None, alone: bool = False) -> Hand:
    """A copy of ``hand`` whose ``link`` has ``mesh`` (its link frame) as collision geometry; ``alone``:
    the only link with geometry (so that points near it are tested against it only)."""
    meshes = {} if alone else dict(hand.link_meshes)
    meshes[link] = hand.link_meshes[link] if mesh is None else mesh
    return dataclasses.replace(hand, link_meshes=meshes, info={})


def _per_point(hand: Hand, points: np.ndarray, contacts: np.ndarray | None = None) -> np.ndarray:
    """Collision of each point alone (one candidate per point), the hand at its central configuration."""
    B = len(points)
    R, t = np.eye(3)[None].repeat(B, 0), np.zeros((B, 3))
    x = hand.central[None].repeat(B, 0)
    c = None if contacts is None else np.broadcast_to(contacts, (B, *contacts.shape))
    return hand_collides(hand, R, t, x, points[:, None], contacts=c)


def _link_in_root(hand: Hand, link: str) -> tuple[trimesh.Trimesh, np.ndarray]:
    """The link's mesh posed in the root frame at the central configuration, and its (4, 4) pose."""
    Rl, pl = hand.link_poses(hand.central)
    i = hand.tree.link_index(link)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rl[0, i], pl[0, i]
    return hand.link_meshes[link].copy().apply_transform(T), T


def _agrees_with_signed_distance(hand: Hand, link: str, slack: float | None, n: int = 4000) -> tuple[int, int]:
    """Points around ``link`` (no contact region near): every point deeper than LINK_TOL_M by trimesh's
    signed distance is caught (nothing is missed); with ``slack``, every caught point is within it of
    being that deep (pieces larger than the mesh only that much). Returns the number of points caught and
    of points in the band (LINK_TOL_M, LINK_TOL_M + 1 mm] that an inner (subsampled) hull misses."""
    mesh, _ = _link_in_root(hand, link)
    rng = np.random.default_rng(0)
    lo, hi = mesh.bounds
    pts = rng.uniform(lo - 0.003, hi + 0.003, (n, 3))
    sd = trimesh.proximity.signed_distance(mesh, pts)  # > 0 inside
    hit = _per_point(hand, pts, contacts=np.full((hand.n_fingers, 3), 10.0))
    deep = sd > LINK_TOL_M + 1e-6
    assert np.all(hit[deep]), f"{link}: {(deep & ~hit).sum()} points deeper than {LINK_TOL_M * 1e3} mm missed"
    if slack is not None:
        assert np.all(sd[hit] > LINK_TOL_M - slack), f"{link}: a point {-sd[hit].min() * 1e3:.2f} mm outside caught"
    band = (sd > LINK_TOL_M) & (sd < LINK_TOL_M + 0.001)
    return int(hit.sum()), int(band.sum())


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


def test_a_batch_answers_as_its_candidates_one_by_one() -> None:
    """Candidates that already collide skip the later links: the batch must still answer exactly as each
    candidate alone, for clouds shared by the batch and per candidate."""
    hand = load_catalog_hand("allegro-3f")
    rng = np.random.default_rng(4)
    B = 24
    x = rng.uniform(hand.lower, hand.upper, size=(B, hand.dof))
    R = np.eye(3)[None].repeat(B, 0)
    t = rng.normal(scale=0.03, size=(B, 3))
    palm = hand.meshes_at(hand.central)[hand.palm_link]
    cloud = _box_cloud(palm.bounds.mean(0) + np.array([0.0, 0.0, 0.08]), (0.06, 0.05, 0.07))
    table = (np.array([0.0, 0.0, 1.0]), float(palm.bounds[0, 2]) - 0.02)
    for support in (None, table):
        batch = hand_collides(hand, R, t, x, cloud, support)
        alone = [bool(hand_collides(hand, R[b:b + 1], t[b:b + 1], x[b:b + 1], cloud, support)[0]) for b in range(B)]
        assert batch.tolist() == alone
        assert 0 < batch.sum() < B  # both answers occur
        per = hand_collides(hand, R, t, x, np.broadcast_to(cloud, (B, *cloud.shape)).copy(), support)
        assert per.tolist() == alone


def test_support_plane() -> None:
    hand = load_catalog_hand("panda-hand")
    R = np.eye(3)[None].repeat(2, 0)
    x = hand.central[None].repeat(2, 0)
    t = np.array([[0, 0, 0.5], [0, 0, 0.0]])
    lowest = min(m.bounds[0, 2] for m in hand.meshes_at(hand.central).values())
    plane = (np.array([0.0, 0.0, 1.0]), 0.5 + lowest - 0.01)  # just below the first pose's lowest point
    far = np.array([[10.0, 10.0, 10.0]])
    assert hand_collides(hand, R, t, x, far, plane).tolist() == [False, True]


def test_thin_round_link_agrees_with_signed_distance() -> None:
    # A 7 mm thin, round palm (a flattened sphere, 642 vertices): an inner hull of a vertex subsample
    # lies up to millimetres inside it and misses the points just past the tolerance.
    plate = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    plate.apply_scale([0.04, 0.03, 0.0035])
    hand = _with_mesh(load_catalog_hand("panda-hand"), "panda_hand", plate, alone=True)
    slack = float(collision_model(hand).excess.max()) + 1e-6
    caught, band = _agrees_with_signed_distance(hand, "panda_hand", slack)
    assert caught > 100 and band > 50


@pytest.mark.parametrize(("name", "link", "convex"), [
    ("shadow-3f", "robot0:ffmiddle", True),  # round, 512 facets: reduced planes
    ("sawyer-gripper", "l_finger", False),  # thin, two boxes
    ("jaco-3f", "thumb_proximal", False),  # concave (89 % of its hull)
    ("jaco-3f", "palm", False),  # 28k faces, a cavity: decomposed
    ("robotiq-2f-85", "left_inner_finger", False),  # three shells
])
def test_catalog_links_agree_with_signed_distance(name: str, link: str, convex: bool) -> None:
    hand = _with_mesh(load_catalog_hand(name), link, alone=True)
    slack = float(collision_model(hand).excess.max()) + 1e-6 if convex else None
    caught, _ = _agrees_with_signed_distance(hand, link, slack)
    assert caught > 20, f"{name} {link}: only {caught} points caught"


def _c_shape() -> trimesh.Trimesh:
    """A curled link: a 270-degree ring sector, 15 mm inner and 25 mm outer radius, 15 mm high."""
    th = np.linspace(0.0, 1.5 * np.pi, 40)
    outer = np.c_[0.025 * np.cos(th), 0.025 * np.sin(th)]
    inner = np.c_[0.015 * np.cos(th[::-1]), 0.015 * np.sin(th[::-1])]
    mesh = trimesh.creation.extrude_polygon(shapely.Polygon(np.vstack([outer, inner])), 0.015)
    assert mesh.is_watertight
    return mesh


def test_concave_link_is_decomposed_and_agrees_with_signed_distance() -> None:
    ring = _c_shape()
    pieces = convex_pieces(ring)
    assert len(pieces) > 1
    hand = _with_mesh(load_catalog_hand("panda-hand"), "panda_hand", ring, alone=True)
    # Pieces overlap by LINK_TOL_M across their cuts and stop at MAX_DEPTH: a few mm larger at most.
    slack = float(collision_model(hand).excess.max()) + 2 * CONCAVITY_M + 1e-3
    _agrees_with_signed_distance(hand, "panda_hand", slack)
    # Points in the ring's hole (9 mm and more from it): inside one hull of the ring, free here.
    mesh, _ = _link_in_root(hand, "panda_hand")
    rng = np.random.default_rng(1)
    r, a = rng.uniform(0.0, 0.006, 300), rng.uniform(0, 2 * np.pi, 300)
    local = np.c_[r * np.cos(a), r * np.sin(a), rng.uniform(0.003, 0.012, 300)]
    hole = trimesh.transform_points(local, _link_in_root(hand, "panda_hand")[1])
    assert np.all(mesh.convex_hull.contains(hole))
    assert not _per_point(hand, hole).any()


def test_tolerance_only_around_the_contact() -> None:
    hand = load_catalog_hand("allegro-3f")
    p, n = hand.tip_frames(hand.central)
    # 3 mm under finger 0's pad (its tip is a 12 mm sphere): within the 5 mm at the contact, beyond the
    # 2 mm elsewhere.
    q = p[0, :1] - 0.003 * n[0, :1]
    assert TIP_TOL_M > 0.003 > LINK_TOL_M
    assert not _per_point(hand, q).any()  # contacts default to the pads: the region applies
    assert _per_point(hand, q, contacts=p[0] + 2 * CONTACT_REGION_M * n[0]).all()  # contact elsewhere


def test_every_shape_of_the_tip_link_counts() -> None:
    # A tip link made of its pad sphere and a second shape (a box) 25 mm away: the box is outside every
    # contact region, so a point 3 mm inside it collides (the whole-link 5 mm tolerance let it through).
    full = load_catalog_hand("allegro-3f")
    tip = full.tree.link_names[int(full.tip_links[0])]
    hand = _with_mesh(full, tip, alone=True)
    off = hand.tip_offsets[0] - 0.025 * hand.tip_normals[0]
    box = trimesh.creation.box(extents=(0.012, 0.012, 0.012))
    box.apply_translation(off)
    hand2 = _with_mesh(hand, tip, trimesh.util.concatenate([hand.link_meshes[tip], box]), alone=True)
    _, T = _link_in_root(hand2, tip)
    inside = trimesh.transform_points((off + np.array([0.003, 0.0, 0.0]))[None], T)  # 3 mm deep
    assert _per_point(hand2, inside).all()
    assert not _per_point(hand, inside).any()  # without the box: nothing there


@pytest.mark.parametrize("name", ["robotiq-3f", "jaco-3f", "robotiq-2f-85"])
def test_pieces_contain_the_mesh(name: str) -> None:
    """Every vertex of every link mesh is inside (or on) one of its link's pieces: conservative."""
    hand = load_catalog_hand(name)
    model = collision_model(hand)
    for li in np.unique(model.links):
        v = hand.link_meshes[hand.tree.link_names[li]].vertices
        inside = np.zeros(len(v), dtype=bool)
        for s in np.flatnonzero(model.links == li):
            pl = model.planes[s, : model.n_facets[s]]
            inside |= (v @ pl[:, :3].T - pl[:, 3]).max(1) <= 1e-7
        assert inside.all(), f"{hand.tree.link_names[li]}: {(~inside).sum()} vertices outside every piece"


def test_huge_mesh_hull_is_bounded_and_conservative() -> None:
    # 10 242 vertices: planes from a 4096-vertex subset, pushed out to all of them.
    ball = trimesh.creation.icosphere(subdivisions=5, radius=0.03)
    ball.apply_scale([1.0, 0.6, 0.3])
    assert len(ball.vertices) > MAX_HULL_POINTS
    (piece,) = convex_pieces(ball)
    assert len(piece.planes) <= MAX_FACETS + 6
    assert (ball.vertices @ piece.planes[:, :3].T - piece.planes[:, 3]).max() <= 1e-12  # every vertex inside
    assert 0.0 < piece.excess < 0.001
    # Not much larger: surface points moved out by the excess (and a little) along their radius are outside
    # (the smallest semi-axis is 9 mm).
    outside = trimesh.sample.sample_surface(ball, 500, seed=0)[0] * (1.0 + piece.excess / 0.009 + 0.02)
    assert np.all((outside @ piece.planes[:, :3].T - piece.planes[:, 3]).max(1) > 0)

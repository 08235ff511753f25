"""Hand-object and hand-table collision at IK solutions, batched.

Each hand link is a convex piece: the convex hull of its collision mesh (else visual), taken on at most
MAX_HULL_VERTICES vertices, as half-spaces ``n . p <= b`` in the link frame. An object point is inside a
link when it is deeper than the link's tolerance behind every facet. Fingertip links -- every link
moved by the joint that moves a tip, i.e. the distal phalanx -- get TIP_TOL_M (their pads touch the
object by design; the IK puts the contact on the pad within 5 mm); other links LINK_TOL_M.

Per link, a bounding-sphere test keeps the (candidate, point) pairs that can collide, the hull's
bounding box rejects most of those, and the facets are then tested one by one on the survivors.

The support plane ``normal . p = offset`` (a table) must have every hull vertex of every link on its
positive side, within LINK_TOL_M.

The same test serves the dataset labels, the evaluation and the service's IK filter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from unigrasp.clouds.fps import farthest_point_sample
from unigrasp.constants import CONTACT_TOL_M
from unigrasp.hands.hand import Hand

#: Penetration allowed for fingertip links (their pads are on the object surface).
TIP_TOL_M = CONTACT_TOL_M
#: Penetration allowed for every other link (and below the support plane).
LINK_TOL_M = 0.002
#: Hulls of larger meshes are taken on an FPS subset of this many vertices.
MAX_HULL_VERTICES = 48


@dataclass
class HandCollisionModel:
    """Convex pieces of a hand, padded to common sizes.

    links : (L,) link indices (into hand.tree.link_names); planes : (L, F, 4) rows [n, b] with
    ``n . p <= b`` inside (padding rows never bind); verts : (L, V, 3) hull vertices (padded by
    repetition); centre : (L, 3), radius : (L,) bounding spheres; tol : (L,) allowed penetration.
    All in link frames.
    """

    links: np.ndarray
    planes: np.ndarray
    verts: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    tol: np.ndarray
    box: np.ndarray
    n_facets: np.ndarray


def _hull(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, 4) facet planes and (V, 3) vertices of the convex hull of at most MAX_HULL_VERTICES points."""
    v = np.unique(np.round(vertices, 9), axis=0)
    if len(v) > MAX_HULL_VERTICES:
        v = v[farthest_point_sample(v, MAX_HULL_VERTICES)]
    try:
        h = ConvexHull(v)
    except QhullError:  # flat or degenerate piece: thicken it a little
        h = ConvexHull(np.vstack([v, v + 1e-4 * np.random.default_rng(0).standard_normal(v.shape)]))
    eq = np.unique(np.round(h.equations, 9), axis=0)  # merge coplanar triangles' planes
    planes = np.hstack([eq[:, :3], -eq[:, 3:]])  # n . p + d <= 0  ->  n . p <= -d
    return planes, h.points[h.vertices]


def collision_model(hand: Hand) -> HandCollisionModel:
    """The hand's convex pieces, computed once per hand and cached on it."""
    cached = hand.info.get("collision_model")
    if isinstance(cached, HandCollisionModel):
        return cached
    names = [n for n in hand.tree.link_names if n in hand.link_meshes]
    # The distal phalanx: every link moved by the same joint as a tip link (a tip link is often a
    # small pad or sphere fixed on it) -- but not the palm, for a fixed jaw.
    tip_joints = {int(hand.tree.link_joint[i]) for i in hand.tip_links} - {-1}
    tips = {hand.tree.link_names[i] for i in hand.tip_links} | {
        n for n in names if int(hand.tree.link_joint[hand.tree.link_index(n)]) in tip_joints}
    pieces = [_hull(np.asarray(hand.link_meshes[n].vertices)) for n in names]
    F = max(len(p) for p, _ in pieces)
    V = max(len(v) for _, v in pieces)
    planes = np.zeros((len(names), F, 4))
    planes[:, :, 3] = 1e9  # padding: 0 . p <= 1e9 always holds
    verts = np.zeros((len(names), V, 3))
    for i, (pl, v) in enumerate(pieces):
        planes[i, : len(pl)] = pl
        verts[i] = v[np.arange(V) % len(v)]
    centre = np.stack([(v.min(0) + v.max(0)) / 2 for _, v in pieces])
    radius = np.array([np.linalg.norm(v - c, axis=1).max() for (_, v), c in zip(pieces, centre, strict=True)])
    tol = np.array([TIP_TOL_M if n in tips else LINK_TOL_M for n in names])
    box = np.stack([np.stack([v.min(0), v.max(0)]) for _, v in pieces])
    n_facets = np.array([len(p) for p, _ in pieces])
    model = HandCollisionModel(np.array([hand.tree.link_index(n) for n in names]), planes, verts, centre, radius, tol,
                               box, n_facets)
    hand.info["collision_model"] = model
    return model


def hand_collides(
    hand: Hand,
    R: np.ndarray,
    t: np.ndarray,
    x: np.ndarray,
    points: np.ndarray,
    support_plane: tuple[np.ndarray, float] | None = None,
) -> np.ndarray:
    """Does the hand, at root poses (R, t) and joints x, penetrate the object points or the table?

    R : (B, 3, 3), t : (B, 3), x : (B, d); points : (P, 3) object cloud (shared) or (B, P, 3).
    support_plane : (normal (3,), offset) -- the hand must stay on the side ``normal . p >= offset``.
    Returns (B,) bool, True where it collides.
    """
    model = collision_model(hand)
    Rl, pl = hand.tree.link_poses(np.atleast_2d(x), model.links)  # (B, L, 3, 3), (B, L, 3) root frame
    Rw = np.einsum("bij,bljk->blik", R, Rl)  # link frames in the world
    tw = np.einsum("bij,blj->bli", R, pl) + t[:, None]
    B = len(R)
    hit = np.zeros(B, dtype=bool)
    if support_plane is not None:
        nrm = np.asarray(support_plane[0], dtype=float)
        nrm = nrm / np.linalg.norm(nrm)
        vw = np.einsum("blij,lvj->blvi", Rw, model.verts) + tw[:, :, None]
        hit |= (vw @ nrm - float(support_plane[1]) < -LINK_TOL_M).any(axis=(1, 2))
    P = np.asarray(points, dtype=float)
    Pb = np.broadcast_to(P, (B, *P.shape[-2:])) if P.ndim == 2 else P
    # Per link (tens of them, not candidates): a bounding-sphere pass keeps the (candidate, point) pairs
    # that can touch, then one matrix product tests them against the link's facets.
    cw = np.einsum("blij,lj->bli", Rw, model.centre) + tw  # (B, L, 3) sphere centres in the world
    for li in range(len(model.links)):
        reach = max(model.radius[li] - model.tol[li], 0.0)
        diff = Pb - cw[:, li, None, :]
        bb, pp = np.nonzero(np.einsum("bpi,bpi->bp", diff, diff) < reach**2)
        if not len(bb):
            continue
        ub = np.unique(bb)
        # Points of those candidates in the link frame, R^T (p - t), one batched product.
        local = (Pb[ub] - tw[ub, li, None, :]) @ Rw[ub, li]
        row = np.searchsorted(ub, bb)
        q = local[row, pp]
        # The hull's bounding box (shrunk by the tolerance) rejects most points, then the facets one by
        # one, each keeping only the points still inside.
        lo, hi = model.box[li, 0] + model.tol[li], model.box[li, 1] - model.tol[li]
        keep = np.flatnonzero(np.all((q > lo) & (q < hi), axis=1))
        for f in range(model.n_facets[li]):
            if not len(keep):
                break
            keep = keep[q[keep] @ model.planes[li, f, :3] - model.planes[li, f, 3] < -model.tol[li]]
        hit[bb[keep]] = True
    return hit
